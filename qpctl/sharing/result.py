"""The typed result of a sharing strategy, which the controller turns into a ``Command``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..hqp import LevelResult

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Shared:
    """What a sharing strategy gives for one tick.

    ``u``: the command before the level-0 clamp; ``assist``: the assistance per command
    component; ``share``: the weight of the correction the joystick force feels (4.8), None
    when the mode gives no force; ``levels``: the QP's levels (empty for an analytic blend);
    ``diagnostics``: numbers for the log, never read by the controller."""

    u: Array
    assist: Array
    share: float | None = None
    levels: tuple[LevelResult, ...] = ()
    diagnostics: dict[str, float] = field(default_factory=dict)
