"""Robot models behind one protocol (:class:`RobotModel`), by the names of the scenario
format's ``robot.model`` (ARCHITECTURE.md, "Scenario files")."""

from __future__ import annotations

from typing import Any

from .base import Level0, RobotModel, planar_twist
from .footprint import Footprint
from .limits import Limits
from .bicycle import Bicycle
from .omnidirectional import Omnidirectional
from .planar_arm import LinkCapsules, PlanarArm
from .unicycle import Unicycle

# the one place a model is registered: by its own ``name``
ROBOTS: dict[str, type] = {cls.name: cls for cls in (Unicycle, Omnidirectional, Bicycle, PlanarArm)}


def make_robot(name: str, **params: Any) -> RobotModel:
    """The model registered as ``name``, built with ``params`` (its dataclass fields)."""
    try:
        cls = ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot model {name!r}: known models are {', '.join(sorted(ROBOTS))}") from None
    return cls(**params)


__all__ = ["ROBOTS", "Bicycle", "Footprint", "Level0", "Limits", "LinkCapsules", "Omnidirectional", "PlanarArm", "RobotModel", "Unicycle",
           "make_robot", "planar_twist"]
