"""A low-pass filter on the joystick before the predictor reads its direction (issue 11).

(7.4) and its fitted shape read phi_t* from one instant's deflection. A tremor of a few hertz
swings that direction from tick to tick, and a sharp likelihood follows every swing, so the
held goal's P_g flickers and a new goal is drawn in whichever direction the stick points at the
instant it is due. The thesis models no tremor; this filter is ours. It is first order on the
command v_op, by the time stamps it is given,

    u_k = u_{k-1} + (1 - exp(-(t_k - t_{k-1}) / tau)) (v_op,k - u_{k-1}),

so it works at any rate (the simulator's ticks, the real traces' 10 Hz). At 5 Hz and tau =
0.2 s it passes 1 / |1 + j 2 pi f tau| = 0.16 of the swing, and it lags a turning driver by
about tau. A released stick resets it: the next push starts from that push, not from a memory
of the last one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


class StickFilter:
    """First-order low-pass of time constant ``tau`` [s] on v_op (module docstring); tau = 0
    passes the command through unchanged."""

    def __init__(self, tau: float) -> None:
        if not (np.isfinite(tau) and tau >= 0):
            raise ValueError("stick filter: tau must be finite and >= 0")
        self.tau = float(tau)
        self.reset()

    def reset(self) -> None:
        self._t: float | None = None
        self._u: Array | None = None

    def __call__(self, t: float, v_op: ArrayLike) -> Array:
        """The filtered command at time ``t`` [s]. A time that does not advance (a caller that
        gives none) restarts the filter at this command, so it is never left holding an old one."""
        u = np.asarray(v_op, dtype=float).reshape(2)
        if self.tau == 0.0 or self._u is None or self._t is None or not float(t) > self._t:
            self._t, self._u = float(t), u.copy()
            return u.copy()
        self._u = self._u + (1.0 - np.exp(-(float(t) - self._t) / self.tau)) * (u - self._u)
        self._t = float(t)
        return self._u.copy()
