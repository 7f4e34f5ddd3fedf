"""References: the robot's wish v_r, with its time stamp, its confidence P_g and its source.

:mod:`.reference` holds the value and the one place P_g is applied; :mod:`.sources` the sources
any caller can plug in (the observation's v_r, a callable ``state -> v_r``, a tracked plan);
:mod:`.servo` the servo laws of chapters 3 and 6 as sources.
"""

from .reference import Reference, trusted
from .sources import FromCallable, FromObservation, ReferenceSource, TimedPlan, TrackedPlan

__all__ = ["FromCallable", "FromObservation", "Reference", "ReferenceSource", "TimedPlan", "TrackedPlan", "trusted"]
