"""Hypothesis profiles: CI (CI=true in the environment) replays a fixed set of examples, so a
run is reproducible; elsewhere every run explores new ones (and keeps its failures in the
local example database)."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
