"""Before/after: every bad input a new user was found to hit, tried on a git revision (checked
out into a temporary worktree) and on the working tree. One JSON object; ``--table`` prints a
Markdown table too.

    OPENBLAS_NUM_THREADS=1 python scripts/bad_inputs.py [REV] [--table]

REV defaults to c8fde49^, the tree before the fixes of the issue on hard edges. Each case is run
in a fresh interpreter of that tree:
- at the edges (``asc run``, ``asc perceive``): the exit status, how many lines were printed, the
  last one (a traceback's last line names its exception) and the wall time (interpreter start
  included);
- inside the control loop (``SharedController.step`` after 20 good ticks at 0.4 m/s): the
  command's largest change from the last good one, whether it is finite, and its faults.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CLI = r"""
import sys
from sim.cli import app
sys.argv = ["asc"] + sys.argv[1:]
app()
"""

FILES = r"""
import struct, sys, zlib
from pathlib import Path
import yaml
repo, tmp = Path(sys.argv[1]), Path(sys.argv[2])
base = yaml.safe_load((repo / "configs/scenarios/assisted_corridor_drift.yaml").read_text())
base["duration"] = 2.0
base["robot"]["config"] = str(repo / base["robot"]["config"])
def scenario(name, **robot):
    data = dict(base, robot={**base["robot"], **robot})
    (tmp / name).write_text(yaml.safe_dump(data))
scenario("good.yaml")
scenario("start_in_wall.yaml", start=[1.0, 1.2, 0.0])
scenario("footprint_in_wall.yaml", start=[1.0, 0.7, 0.0])
group = dict(base, task="group_joining", mode="autonomous",
             world={"corridor": {"width": 30.0, "length": 40.0},
                    "groups": [{"members": [[19.5, 0.0, 1.5708], [20.5, 0.0, 1.5708]]}],
                    "people": [{"pose": [15.3, 3.0, 0.0]}]},
             robot={**base["robot"], "start": [15.0, 3.0, 0.0]})
(tmp / "start_on_person.yaml").write_text(yaml.safe_dump(group))
(tmp / "binary.yaml").write_bytes(bytes(range(256)) * 4)
PNG = b"\x89PNG\r\n\x1a\n"
def chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
def png(w, h):
    return PNG + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(b"\x00")) + chunk(b"IEND", b"")
(tmp / "scenario.png").write_bytes(png(64, 48))
(tmp / "folder").mkdir()
import cv2, numpy as np
cv2.imwrite(str(tmp / "tiny.png"), np.zeros((1, 1, 3), np.uint8))
cv2.imwrite(str(tmp / "huge.png"), np.zeros((8000, 8000, 3), np.uint8))  # a real one, as a user has
def camera(name, w, h):
    (tmp / name).write_text(yaml.safe_dump({"width": w, "height": h, "fx": w * 0.7, "fy": w * 0.7,
                                            "cx": w / 2, "cy": h / 2, "h": 0.8}))
camera("camera_640.yaml", 640, 480)
camera("camera_8000.yaml", 8000, 8000)
"""

# (name, asc arguments; {tmp} is the folder of the files above)
EDGE_CASES = [
    ("asc run on a binary file", ["run", "{tmp}/binary.yaml", "--out", "{tmp}/o1", "--no-figure"]),
    ("asc run on a PNG", ["run", "{tmp}/scenario.png", "--out", "{tmp}/o2", "--no-figure"]),
    ("asc run on a folder", ["run", "{tmp}/folder", "--out", "{tmp}/o3", "--no-figure"]),
    ("asc run --seed -1", ["run", "{tmp}/good.yaml", "--seed", "-1", "--out", "{tmp}/o4", "--no-figure"]),
    ("robot.start inside the wall", ["run", "{tmp}/start_in_wall.yaml", "--out", "{tmp}/o5", "--no-figure"]),
    ("the footprint across the wall", ["run", "{tmp}/footprint_in_wall.yaml", "--out", "{tmp}/o6", "--no-figure"]),
    ("the footprint on a person", ["run", "{tmp}/start_on_person.yaml", "--out", "{tmp}/o7", "--no-figure"]),
    ("asc perceive a 1 x 1 image", ["perceive", "{tmp}/tiny.png", "--camera", "{tmp}/camera_640.yaml"]),
    ("asc perceive an 8000 x 8000 image", ["perceive", "{tmp}/huge.png", "--camera", "{tmp}/camera_8000.yaml"]),
]

STEP = r"""
import json, sys
import numpy as np
from pathlib import Path
if Path("qpctl/config.py").exists():
    from qpctl.config import ControllerConfig
    from qpctl.observation import Observation
else:  # the tree before the controller was split into parts
    from qpctl.controller import ControllerConfig, Observation
from qpctl.controller import SharedController
kind = sys.argv[1]
task = "navigation" if "danger" in kind or "v_r" in kind else "corridor_following"
ctrl = SharedController(ControllerConfig(task=task, mode="analytic"))
dt, v = 0.05, np.array([0.4, 0.0])
extra = dict(v_r=np.array([0.4, 0.0]), danger_distance=2.0) if task == "navigation" else {}
last = None
for k in range(20):
    last = ctrl.step(Observation(t=k * dt, v_op=v, joystick_t=k * dt, **extra)).u
t = 20 * dt
bad = {
    "time stamp going backward": dict(t=t - 5 * dt, joystick_t=t - 5 * dt),
    "time stamp repeated": dict(t=19 * dt, joystick_t=19 * dt),  # the last good tick's, exactly
    "joystick stamp in the future": dict(t=t, joystick_t=t + 1.0),
    "v_op = None": dict(t=t, joystick_t=t, v_op=None),
    "time stamp None": dict(t=None, joystick_t=t),
    "time stamp a string": dict(t="soon", joystick_t=t),
    "negative danger_distance": dict(t=t, joystick_t=t, danger_distance=-1.0),
    "v_r without danger_distance": dict(t=t, joystick_t=t, danger_distance=None),
}[kind]
fields = dict(dict(v_op=v, **extra), **bad)
try:
    cmd = ctrl.step(Observation(**fields))
    u = np.asarray(cmd.u, dtype=float)
    print(json.dumps({"finite": bool(np.all(np.isfinite(u))), "change": float(np.max(np.abs(u - last))),
                      "faults": list(cmd.faults)}))
except Exception as exc:
    print(json.dumps({"exception": f"{type(exc).__name__}: {exc}"[:160]}))
"""

LOOP_CASES = ["time stamp going backward", "time stamp repeated", "joystick stamp in the future", "v_op = None",
              "time stamp None", "time stamp a string", "negative danger_distance", "v_r without danger_distance"]


def _python(tree: Path, code: str, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin", "COLUMNS": "120"}
    try:
        return subprocess.run([sys.executable, "-c", code, *args], cwd=tree, env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(args, -1, "", f"timed out after {timeout:.0f} s")


def edge(tree: Path, tmp: Path, args: list[str]) -> dict:
    t0 = time.perf_counter()
    p = _python(tree, CLI, *[a.format(tmp=tmp) for a in args])
    lines = [line for line in (p.stdout + p.stderr).splitlines() if line.strip()]
    return {"exit": p.returncode, "lines": len(lines), "last": lines[-1].strip()[:160] if lines else "",
            "seconds": round(time.perf_counter() - t0, 1)}


def loop(tree: Path, kind: str) -> dict:
    p = _python(tree, STEP, kind)
    try:
        return json.loads(p.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return {"exception": (p.stderr.strip().splitlines() or ["no output"])[-1][:160]}


def cases(tree: Path, tmp: Path) -> dict[str, dict]:
    _python(tree, FILES, str(tree), str(tmp)).check_returncode()
    out = {name: edge(tree, tmp, args) for name, args in EDGE_CASES}
    out.update({kind: loop(tree, kind) for kind in LOOP_CASES})
    return out


def _cell(r: dict) -> str:
    if "exit" in r:
        return f"exit {r['exit']}, {r['lines']} line{'s' * (r['lines'] != 1)}, {r['seconds']} s: `{r['last']}`"
    if "exception" in r:
        return f"raises `{r['exception']}`"
    return f"{'finite' if r['finite'] else 'NOT finite'}, change {r['change']:.3f}, faults {r['faults'] or 'none'}"


def main() -> None:
    positional = [a for a in sys.argv[1:] if not a.startswith("--")]
    rev = positional[0] if positional else "c8fde49^"
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(old), rev], check=True,
                       capture_output=True)
        try:
            (Path(tmp) / "a").mkdir()
            (Path(tmp) / "b").mkdir()
            before, after = cases(old, Path(tmp) / "a"), cases(REPO, Path(tmp) / "b")
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(old)], capture_output=True)
    rows = [{"input": k, "before": before[k], "after": after[k]} for k in before]
    print(json.dumps({"script": "bad_inputs", "revision": rev, "cases": rows}))
    if "--table" in sys.argv:
        print(f"\n| input | {rev} | working tree |\n|---|---|---|")
        for r in rows:
            print(f"| {r['input']} | {_cell(r['before'])} | {_cell(r['after'])} |")


if __name__ == "__main__":
    main()
