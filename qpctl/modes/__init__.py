"""The modes: each a named recipe of a reference, task terms and a sharing strategy, built for
one controller. This is the one place they are registered; a new mode is a new recipe and one
line here, never a branch in the controller. ``asc run --mode`` and the config's unknown-mode
error list them from here.
"""

from __future__ import annotations

from . import corridor, doorway, group, navigation
from .base import ANY_ROBOT, Mode, Recipe, UserAlone

_NONE = "the user's command alone"
MODES: dict[tuple[str, str], Mode] = {
    (m.task, m.name): m
    for m in (
        Mode(corridor.TASK, "none", "none", (), _NONE, UserAlone.build, robots=ANY_ROBOT), *corridor.MODES,
        Mode(doorway.TASK, "none", "none", (), _NONE, UserAlone.build, robots=ANY_ROBOT), *doorway.MODES,
        Mode(navigation.TASK, "none", "none", (), _NONE, UserAlone.build, robots=ANY_ROBOT), *navigation.MODES,
        *group.MODES,
    )
}


def _by_task(modes) -> dict[str, tuple[str, ...]]:
    out: dict[str, tuple[str, ...]] = {}
    for task, name in modes:
        out[task] = out.get(task, ()) + (name,)
    return out


TASK_MODES: dict[str, tuple[str, ...]] = _by_task(MODES)  # each task's modes, in registration order

def catalogue() -> dict[str, dict[str, dict]]:
    """Every mode by task, as ``configs/modes.yaml`` lists them: its reference, terms,
    sharing and the robots it is for."""
    out: dict[str, dict[str, dict]] = {}
    for (task, name), m in MODES.items():
        out.setdefault(task, {})[name] = {"reference": m.reference, "terms": list(m.terms), "sharing": m.sharing,
                                          "robots": "any" if m.robots is None else list(m.robots)}
    return out


__all__ = ["MODES", "Mode", "Recipe", "TASK_MODES", "catalogue"]
