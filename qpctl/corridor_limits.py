"""The theta_m limits of assisted corridor following, (4.11)-(4.12), with this library's corrections.

The thesis (4.1.5) sets the hard and safe limits of theta_m's activation interval (4.3) from the
corridor width W_cor, the camera height h and three margins:

    theta_m^+  = arctan((W_cor - 2 margin_r) / h)                   (4.11)
    theta_m^s+ = arctan((W_cor - 2 margin_r - 2 margin_act) / h)
    theta_m^-  = arctan((2 margin_l - W_cor) / h)                    (4.12)
    theta_m^s- = arctan((2 margin_l + 2 margin_act - W_cor) / h)

Corrections (README, "Where the printed thesis fails in true geometry"):

* the denominators are 2h: the margins are camera-to-wall distances, and at psi = 0 a camera
  ``margin`` from a wall sees tan theta_m = (W_cor/2 - margin) / h = (W_cor - 2 margin) / (2h);
* the margins printed in 4.1.5 (0.15 m, 0.60 m, margin_act 0.30 m) let the chair touch a wall
  while theta_m is still inside its limits. With ``margins_from_footprint`` (the default) the
  hard margins are what the footprint needs: the distance from the camera to the footprint's
  side, plus the lateral sweep of the footprint's front corner at the heading allowance;
  margin_act is then 0.15 m, since 0.30 m leaves no safe interval in the 1.8 m corridor.

Pure: no files, no state. ``sim.config`` and :meth:`qpctl.controller.ControllerConfig.for_robot`
both use :func:`theta_m_limits`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import non_negative
from .frames import Mount
from .robots import Footprint


@dataclass(frozen=True)
class CorridorMargins:
    """Margins of (4.11)-(4.12) [m] and how the hard ones are found.

    ``margin_left`` / ``margin_right``: camera to the left / right wall at the hard limits (4.1.5),
    used only when ``margins_from_footprint`` is false; ``margin_act``: the safe interval's extra
    margin (4.1.5 prints 0.30 m; ours 0.15 m, see the module docstring); ``heading_allowance``
    [rad]: the heading the footprint margins allow for (ours).
    """

    margin_left: float = 0.15
    margin_right: float = 0.60
    margin_act: float = 0.15
    margins_from_footprint: bool = True
    heading_allowance: float = 0.3

    def __post_init__(self) -> None:
        if not non_negative(self.margin_left, self.margin_right, self.margin_act, self.heading_allowance):
            raise ValueError("corridor_assist: margins and heading_allowance must not be negative")


def hard_margins(mount: Mount, footprint: Footprint, margins: CorridorMargins = CorridorMargins()) -> tuple[float, float]:
    """(margin_l, margin_r): camera-to-wall distances at theta_m^- and theta_m^+ [m]."""
    if not margins.margins_from_footprint:
        return margins.margin_left, margins.margin_right
    sweep = (footprint.length - footprint.axle_from_rear) * np.sin(margins.heading_allowance)
    return float(footprint.width / 2 - mount.w + sweep), float(footprint.width / 2 + mount.w + sweep)


def theta_m_limits(
    width: float, mount: Mount, footprint: Footprint, margins: CorridorMargins = CorridorMargins()
) -> tuple[float, float, float, float]:
    """(theta_m^-, theta_m^s-, theta_m^s+, theta_m^+) of (4.11)-(4.12) with the denominators 2h,
    for a corridor ``width`` [m] wide and the corridor camera ``mount`` (its h, and its w when the
    margins come from the ``footprint``). Raises ValueError when the margins leave no safe interval.
    """
    m_left, m_right = hard_margins(mount, footprint, margins)
    h, act = mount.h, margins.margin_act
    upper = float(np.arctan((width - 2 * m_right) / (2 * h)))  # (4.11)
    upper_safe = float(np.arctan((width - 2 * m_right - 2 * act) / (2 * h)))
    lower = float(np.arctan((2 * m_left - width) / (2 * h)))  # (4.12)
    lower_safe = float(np.arctan((2 * m_left + 2 * act - width) / (2 * h)))
    if not lower < lower_safe <= upper_safe < upper:
        raise ValueError(f"corridor_assist: margins leave no safe theta_m interval in a {width} m corridor")
    return lower, lower_safe, upper_safe, upper
