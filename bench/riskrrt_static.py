"""Benchmark (not a test): the Risk-RRT static-obstacle test, python-fcl against the exact vectorised
rectangle-vs-segment test of ``planners.riskrrt.walls`` (separating axes in numpy). Prints one JSON
object; every figure comes from this one run.

The world: a 30 m corridor 2 m wide, six 0.9 m doors alternating between the walls, each door frame
two 0.15 m jambs perpendicular to the wall at the gap's ends (20 segments). The batch: 10,000
footprint poses (the default 1.2 x 0.7 m footprint) drawn with a seeded generator over
x in [0, 30], y in [-1.3, 1.3], any heading (about two thirds touch a wall or a jamb).

- ``numpy``: ``walls.footprint_hits`` on the whole batch, median of ``REPEATS`` runs [ms].
- ``fcl_loop``: one fcl box whose transform is set per pose, collided with a
  ``DynamicAABBTreeCollisionManager`` holding the walls (each a vertical quad of two triangles, the
  segment extruded: the same geometry as the numpy test) [ms for the batch].
- ``fcl_pairwise``: the same box collided with each wall object in turn by ``fcl.collide``, stopped
  at the first contact [ms].
- ``agree``: poses on which fcl and numpy give the same answer (out of the batch).
fcl figures are null when python-fcl is not installed (``pip install python-fcl``).
"""

from __future__ import annotations

import json
import platform
import time

import numpy as np

from planners.riskrrt.walls import footprint_box, footprint_hits
from qpctl.robots import Footprint

REPEATS = 7
N_POSES = 10_000
SEED = 20240601


def corridor(length: float = 30.0, width: float = 2.0, doors: int = 6, door_width: float = 0.9,
             jamb: float = 0.15) -> np.ndarray:
    """Wall and door-frame segments (M, 4) of the benchmark corridor (module docstring)."""
    segs = []
    centres = np.linspace(length / (doors + 1), length * doors / (doors + 1), doors)
    for side, y in ((0, width / 2), (1, -width / 2)):
        cuts = [(c - door_width / 2, c + door_width / 2) for k, c in enumerate(centres) if k % 2 == side]
        x0 = 0.0
        out = 1.0 if y > 0 else -1.0
        for a, b in cuts:
            segs.append((x0, y, a, y))
            segs += [(a, y, a, y + out * jamb), (b, y, b, y + out * jamb)]
            x0 = b
        segs.append((x0, y, length, y))
    return np.array(segs, dtype=float)


def poses(rng: np.random.Generator, n: int, length: float = 30.0) -> np.ndarray:
    return np.column_stack([rng.uniform(0, length, n), rng.uniform(-1.3, 1.3, n), rng.uniform(-np.pi, np.pi, n)])


def median_ms(fn, repeats: int = REPEATS) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times)), out


def fcl_world(fcl, segments: np.ndarray):
    objs = []
    for x1, y1, x2, y2 in segments:
        m = fcl.BVHModel()
        m.beginModel(4, 2)
        verts = np.array([[x1, y1, -0.5], [x2, y2, -0.5], [x2, y2, 0.5], [x1, y1, 0.5]])
        m.addSubModel(verts, np.array([[0, 1, 2], [0, 2, 3]]))
        m.endModel()
        objs.append(fcl.CollisionObject(m, fcl.Transform()))
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(objs)
    manager.setup()
    return objs, manager


def fcl_robot(fcl, footprint: Footprint):
    centre, half = footprint_box(footprint)
    return fcl.CollisionObject(fcl.Box(2 * half[0], 2 * half[1], 0.5), fcl.Transform()), centre


def set_pose(fcl, obj, centre: np.ndarray, pose: np.ndarray) -> None:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([pose[0] + c * centre[0] - s * centre[1], pose[1] + s * centre[0] + c * centre[1], 0.0])
    obj.setTransform(fcl.Transform(rot, t))


def fcl_loop(fcl, robot, centre, manager, batch: np.ndarray) -> np.ndarray:
    out = np.zeros(len(batch), dtype=bool)
    for i, pose in enumerate(batch):
        set_pose(fcl, robot, centre, pose)
        data = fcl.CollisionData()  # a fresh result per query (stale results otherwise, peers.md)
        manager.collide(robot, data, fcl.defaultCollisionCallback)
        out[i] = data.result.is_collision
    return out


def fcl_pairwise(fcl, robot, centre, objs, batch: np.ndarray) -> np.ndarray:
    out = np.zeros(len(batch), dtype=bool)
    request = fcl.CollisionRequest()
    for i, pose in enumerate(batch):
        set_pose(fcl, robot, centre, pose)
        for wall in objs:
            if fcl.collide(robot, wall, request, fcl.CollisionResult()) > 0:
                out[i] = True
                break
    return out


def main() -> None:
    footprint = Footprint()
    segments = corridor()
    batch = poses(np.random.default_rng(SEED), N_POSES)
    numpy_ms, hits = median_ms(lambda: footprint_hits(footprint, batch, segments))
    report: dict = {
        "benchmark": "riskrrt_static", "poses": N_POSES, "segments": int(len(segments)), "footprint": [footprint.length, footprint.width],
        "hit_fraction": float(np.mean(hits)), "numpy_ms": round(numpy_ms, 3),
        "numpy_us_per_pose": round(1e3 * numpy_ms / N_POSES, 4),
        "python": platform.python_version(), "numpy": np.__version__,
    }
    try:
        import fcl
    except ImportError:
        report.update(fcl=None, fcl_loop_ms=None, fcl_pairwise_ms=None, agree=None, choice="numpy")
        print(json.dumps(report))
        return
    objs, manager = fcl_world(fcl, segments)
    robot, centre = fcl_robot(fcl, footprint)
    loop_ms, loop_hits = median_ms(lambda: fcl_loop(fcl, robot, centre, manager, batch), repeats=3)
    pair_ms, pair_hits = median_ms(lambda: fcl_pairwise(fcl, robot, centre, objs, batch), repeats=3)
    disagree = np.flatnonzero(loop_hits != hits)
    report.update(
        fcl=getattr(fcl, "__version__", "installed"),
        fcl_loop_ms=round(loop_ms, 3), fcl_loop_us_per_pose=round(1e3 * loop_ms / N_POSES, 3),
        fcl_pairwise_ms=round(pair_ms, 3),
        agree=int(N_POSES - disagree.size), agree_pairwise=int(np.sum(pair_hits == hits)),
        speedup_numpy_over_fcl_loop=round(loop_ms / numpy_ms, 1),
        choice="numpy" if numpy_ms < min(loop_ms, pair_ms) else "fcl",
    )
    print(json.dumps(report))


if __name__ == "__main__":
    main()
