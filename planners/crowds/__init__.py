"""Crowd episodes on real pedestrians (issue "Risk-RRT", real crowds): the ETH/UCY annotations
replayed (``replay``), the closed loop of a planner, its tracker and the chair among them
(``episode``), and the social-navigation measures of a trace (``measures``)."""

from .episode import Crossing, Loop, Route, Schedule, crossings, run, snapshot
from .measures import Measures, Trace, measure, people_distances
from .replay import SCENES, CrowdReplay, PeopleAt, Sequence, load_scene, parse_groups, parse_obsmat

__all__ = [
    "SCENES",
    "CrowdReplay",
    "Crossing",
    "Loop",
    "Measures",
    "PeopleAt",
    "Route",
    "Schedule",
    "Sequence",
    "Trace",
    "crossings",
    "load_scene",
    "measure",
    "parse_groups",
    "parse_obsmat",
    "people_distances",
    "run",
    "snapshot",
]
