"""What a mode is: a named recipe of a reference, task terms and a sharing strategy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from ..faults import Unsafe
from ..hqp import HQPResult
from ..sharing.result import Shared

Array = NDArray[np.float64]


class Recipe(Protocol):
    """A mode built for one controller: its memories (carried by odometry and shown each
    tick's observation by the controller) and one call per tick."""

    memories: tuple

    def __call__(self, tick) -> Shared: ...


@dataclass(frozen=True)
class Mode:
    """``task`` x ``name``, what it is made of (for listings: ``reference``, ``terms``,
    ``sharing``), and ``build(config, robot) -> Recipe``. ``external``: its reference is
    shared by (7.8), so a reference without ``danger_distance`` is an input fault.
    ``robots``: the robot models (by name) it is written for, None for any: the servo laws of
    chapters 3, 4 and 6 solve for the unicycle's (v, omega)."""

    task: str
    name: str
    reference: str
    terms: tuple[str, ...]
    sharing: str
    build: Callable[[object, object], Recipe]
    external: bool = False
    robots: tuple[str, ...] | None = ("unicycle",)

    def describe(self) -> str:
        terms = ", ".join(self.terms) or "none"
        robots = "any robot" if self.robots is None else ", ".join(self.robots)
        return f"{self.name}: reference {self.reference}; terms {terms}; sharing {self.sharing}; for {robots}"

    def check_robot(self, robot) -> None:
        """Raise ValueError, naming the modes that would do, when ``robot`` is not one it is for."""
        if self.robots is not None and robot.name not in self.robots:
            raise ValueError(f"mode {self.task}/{self.name} is for {', '.join(self.robots)}, not {robot.name}")


class QP:
    """The warm start a controller's QP forms carry from tick to tick, and how a result is
    taken: a level not solved is unsafe, and the fault names the level."""

    def __init__(self, solver: str) -> None:
        self.solver = solver
        self.warm: tuple = ()

    def take(self, result: HQPResult, diag: dict[str, float]) -> Array:
        if not result.ok:
            kind, level = result.status.split(":")[:2]  # "truncated: level 3: why" -> qp_truncated_level_3
            raise Unsafe(f"qp_{kind}_{level.strip().replace(' ', '_')}")
        self.warm = result.warm
        diag["solve_us"] = result.solve_time * 1e6
        for i, level in enumerate(result.levels):
            diag[f"residual_{i + 1}"] = level.residual
        return result.u


class UserAlone:
    """``none``: the user's command, limited to level 0, as it is."""

    memories: tuple = ()

    @classmethod
    def build(cls, config, robot) -> UserAlone:
        """A mode's recipe builder (the user alone needs neither)."""
        return cls()

    def __call__(self, tick) -> Shared:
        return Shared(tick.v_op, np.zeros_like(tick.v_op))


ANY_ROBOT = None  # Mode.robots of a mode written for any robot model
