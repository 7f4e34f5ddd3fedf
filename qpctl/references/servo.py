"""The servo laws of chapters 3 and 6 as reference sources, with the latches each law keeps.

The laws themselves are in :mod:`qpctl.laws`; here is what a controller needs around them: which
doorpost counts (4.2.2), the branch latch and alpha_L hold of (4.16), the group's Z_max latch
(6.14) and its last sighting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..activation import ramp
from ..checks import finite
from ..faults import Unsafe
from ..features.corridor import CorridorFeatures
from ..features.doorpost import DoorpostFeature
from ..features.group import GroupFeatures
from ..frames import Mount
from ..laws import (
    OPEN_LOOP_OMEGA,
    DoorwayLawOutput,
    GroupLawOutput,
    corridor_following,
    corridor_following_printed,
    doorway_passing,
    doorway_passing_printed,
    group_joining_stack,
    group_orbit,
)
from ..sharing.doorway import doorway_alpha

Array = NDArray[np.float64]


# -- corridor (3.2) ------------------------------------------------------------------------------
def corridor_omega(f: CorridorFeatures, config, theta_m_star: float, v: float, printed: bool = False,
                   jacobian: Array | None = None) -> float:
    """omega of the corridor law at forward speed v: (3.14) as printed, or the corrected law
    (``jacobian``: the features' J of (3.12) at the corridor mount, when the caller has it)."""
    if printed:
        return corridor_following_printed(f, config.corridor_mount, v, config.corridor_law.lam, theta_m_star)
    return corridor_following(f, config.corridor_mount, v, theta_m_star, config.corridor_law, jacobian)


# -- doorway (3.3, 4.2) --------------------------------------------------------------------------
@dataclass(frozen=True)
class DoorwayAim:
    """The doorpost that counts this tick and its sharing weights (4.14)-(4.16)."""

    alpha: float
    alpha_I: float
    alpha_L: float
    law: DoorwayLawOutput
    post: DoorpostFeature

    def diagnostics(self, alpha: float, omega_r: float) -> dict[str, float]:
        return {"alpha": alpha, "alpha_I": self.alpha_I, "alpha_L": self.alpha_L, "omega_r": omega_r,
                "phi_d": self.post.phi_d, "phi_star": self.law.phi_star, "phi_error": self.law.error,
                "r": self.post.r, "circular": self.law.branch}


def doorpost_weight(f: DoorpostFeature, mount: Mount, fade: float) -> float:
    """How much a doorpost counts in the assisted doorway (corrects 4.2.2): its weight fades
    over ``fade`` rad before the edge of the field of view, and as it falls behind the wheel
    axis (bearing beyond -+pi/2 from the heading), where driving forward cannot hit it. As
    printed, a doorpost behind the camera still counts and the blend can settle circling it."""
    in_view = float(ramp(abs(f.phi_d), mount.fov / 2, mount.fov / 2 - fade))
    bearing = abs(float(np.arctan2(np.sin(mount.theta - f.phi_d), np.cos(mount.theta - f.phi_d))))
    ahead = float(ramp(bearing, np.pi / 2 + 2 * fade, np.pi / 2))
    return in_view * ahead


class DoorwayServo:
    """(3.30) on each doorpost seen, with its branch latch and the alpha_L hold of (4.16); the
    doorpost of largest alpha counts. ``single``: the autonomous law servos one doorpost, the
    nearest at its first sighting (3.3)."""

    def __init__(self, config, single: bool = False) -> None:
        self.config, self.single = config, single
        self.circular: dict[int, bool] = {}
        self.hold: dict[int, float] = {}
        self.last_level: dict[int, float] = {}
        self.target: int | None = None

    def __call__(self, tick) -> DoorwayAim | None:
        c = self.config
        law = doorway_passing_printed if c.printed_laws else doorway_passing
        seen = [f for f in tick.obs.doorposts if f.valid and finite(f.phi_d, f.r) and f.r > 0]
        if self.single:
            if self.target is None and seen:
                self.target = min(seen, key=lambda f: f.r).ident
            seen = [f for f in seen if f.ident == self.target]
        best = None
        for f in seen:
            aim = self._aim(f, law)
            if best is None or aim.alpha > best.alpha:
                best = aim
        if best is None:
            tick.faults.append("doorpost_not_seen")
        return best

    def _aim(self, f: DoorpostFeature, law) -> DoorwayAim:
        c = self.config
        was_circular = self.circular.get(f.ident, False)
        out = law(f, c.door_mount, c.doorway_law, was_circular)
        self.circular[f.ident] = out.circular
        alpha, a_i, a_l = doorway_alpha(f.r, out.error, self.hold.get(f.ident), c.doorway_assist)
        if not out.circular:
            self.last_level[f.ident] = a_l
        elif not was_circular and not c.printed_laws:
            # (4.16): alpha_L keeps the value it had when r reached m, before the switch
            self.hold[f.ident] = self.last_level.get(f.ident, a_l)
            alpha, a_i, a_l = doorway_alpha(f.r, out.error, self.hold[f.ident], c.doorway_assist)
        elif not was_circular:
            self.hold[f.ident] = a_l
        if not c.printed_laws:
            alpha *= doorpost_weight(f, c.door_mount, c.fov_fade)
        return DoorwayAim(alpha, a_i, a_l, out, f)


# -- group joining (chapter 6) -------------------------------------------------------------------
class GroupServo:
    """The law of ``config.group`` on the laser's group features, Z_max of (6.14) latched at the
    first sighting; :meth:`search` is the open-loop turn toward where the group was last seen
    (6.4.3: the robot first faces the group)."""

    def __init__(self, config) -> None:
        self.params = config.group
        self.z_max: float | None = None
        self.last: GroupFeatures | None = None

    def search(self) -> Array:
        side = 1.0 if self.last is None else -np.sign(self.last.x_h) or 1.0
        return np.array([0.0, side * OPEN_LOOP_OMEGA])

    def __call__(self, tick) -> tuple[GroupLawOutput, dict[str, float]] | None:
        f = tick.obs.group
        if f is None or not f.valid or not finite(f.as_array()):
            tick.faults.append("group_not_seen")
            return None
        g = self.params
        self.last = f
        if self.z_max is None and f.z_h > 0:
            self.z_max = float(np.hypot(f.x_h, f.z_h))
        if g.law == "orbit":
            out = group_orbit(f, g.laser, g.orbit)
        else:
            try:
                out = group_joining_stack(f, g.laser, self.z_max, g.stack_params())
            except ValueError:  # the printed ramps of (6.14) do not exist for Z_max <= 4 Z_h*
                raise Unsafe("group_ramps_undefined") from None
        diag = {"z_h": f.z_h, "x_h": f.x_h, "l_h": f.l_h, "h_zh": float(out.h[0]), "h_xh": float(out.h[1]),
                **out.diagnostics}
        if out.move != "closed_loop":
            tick.faults.append(f"group_open_loop_{out.move}")
        return out, diag
