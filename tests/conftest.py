"""Hypothesis profiles. By default a run replays a fixed set of examples (derandomised), so the
suite, CI included, is reproducible: a failure is the code's, not the draw's. Set
HYPOTHESIS_EXPLORE=1 to explore new examples (failures are kept in the local example database);
a failure found that way is a bug to fix or to record, not a flaky test."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile("explore" if os.environ.get("HYPOTHESIS_EXPLORE") else "ci")
