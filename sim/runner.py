"""The tick loop: true-geometry sensors -> user -> SharedController -> exact unicycle integration.

Features come from the actual pose and the true cameras; the controller sees only its own model
of the cameras (with the scenario's calibration errors). Nothing integrates an interaction matrix.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from planners.social_costs import InteractionSpace, PersonalSpace
from qpctl.controller import Command, ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures
from qpctl.frames import Mount
from qpctl.haptics import SpringJoystick
from qpctl.modes import MODES
from qpctl.robots import Omnidirectional, Unicycle

from . import sensors
from .config import (ConfigError, Scenario, check_start, load_controller, load_laser, load_replay, load_robot, load_scenario,
                     load_social, validate)
from .humans import SOCIAL_COLUMNS, GroupScene, footprint_outline, social_clearance
from .intention import INTENT_COLUMNS, INTENT_STREAM, IntentionLoop, IntentionSetup, build_intention, crowd_scene
from .geometry import footprint_world, polygon_point_distance, polygon_segment_distance
from .metrics import summarise
from .planning import PLANNER_STREAM, PlannerLoop, PlannerSetup, build_planner
from .replayed import Placement
from .users import IdealUser, make_user
from .world import Door, World

Array = NDArray[np.float64]

COLUMNS = (
    "t,x,y,theta,v,vy,omega,v_op,omega_op,v_op_raw,omega_op_raw,v_int,omega_int,alpha_v,alpha_omega,"
    "v_blend,omega_blend,x_f,theta_m,h_xf,h_theta_m,phi_d,phi_error,r,phi_star,alpha,alpha_I,alpha_L,"
    "circular,r_true,f_x,f_y,clearance,door_clearance,clamped,bound_violation,step_us,qp_us,faults"
).split(",")
# group_joining runs add the scene's measures of each tick (sim.humans.GroupScene.record)
GROUP_COLUMNS = (
    "meeting_error,facing_error,heading_error,z_error,x_error,l_error,in_view,members_in_view,people_distance,"
    "intimate_distance,o_space_clearance,encroaching"
).split(",")


@dataclass(frozen=True)
class Setup:
    scenario: Scenario
    world: World
    robot: Unicycle | Omnidirectional
    cameras: dict[str, Mount]
    models: dict[str, Mount]
    controller: ControllerConfig
    door: Door | None
    laser: tuple[Mount, float] | None = None  # navigation and runs with people: the true laser and its range
    personal: PersonalSpace | None = None  # runs with people: the personal space encroachments are measured with
    interaction: InteractionSpace | None = None  # runs with people: the groups' interaction spaces
    intention: IntentionSetup | None = None  # navigation with an intention block (sim.intention)
    planner: PlannerSetup | None = None  # navigation with a planner block (sim.planning)
    replay: Placement | None = None  # world.replay: real pedestrians replayed (sim.replayed)

    @property
    def people(self) -> bool:
        """The run simulates people (group_joining, or navigation in a world with people)."""
        return self.personal is not None


@dataclass
class Run:
    setup: Setup
    rows: dict[str, np.ndarray]
    result: dict


def prepare(scn: Scenario, base: Path, mode: str | None = None, seed: int | None = None) -> Setup:
    """Everything a run needs, every value checked: a bad one raises :class:`ConfigError`
    before the first tick."""
    if mode is not None or seed is not None:
        over = {**({"mode": mode} if mode else {}), **({"seed": seed} if seed is not None else {})}
        scn = validate(Scenario, {**scn.model_dump(), **over}, f"scenario {scn.name} with --mode/--seed")
    if scn.seed < 0:  # numpy's generators take non-negative seeds only
        raise ConfigError(f"scenario {scn.name}: seed: must be a non-negative integer, got {scn.seed}")
    world = World.from_spec(scn.world)
    robot, cams, models = load_robot(scn.robot, base)
    try:
        MODES[(scn.task, scn.mode)].check_robot(robot)
    except ValueError as exc:
        raise ConfigError(f"scenario {scn.name}: robot.model: {exc}") from None
    check_start(scn, robot.footprint, world.segments)
    door = world.first_door_ahead(scn.robot.start[0]) if scn.task == "doorway_passing" else None
    ctrl = load_controller(scn, base, robot, models)
    if door is not None:
        ctrl = replace(ctrl, door_mount=models["door_left" if door.side == "left" else "door_right"])
    with_people = scn.task == "group_joining" or scn.world.crowded
    laser = load_laser(scn.robot, base) if with_people or scn.task == "navigation" else None
    social = load_social() if with_people else None
    personal = social.personal() if social is not None else None
    intention = (build_intention(scn.intention, world, robot, scn.dt, len(scn.world.groups))
                 if scn.intention is not None else None)
    if scn.task == "group_joining":
        try:  # the people and the group as the laser sees them from the start: bad geometry ends here
            GroupScene.from_world(scn.world.people, scn.world.groups, *laser, robot.footprint, personal).observation(
                0.0, np.asarray(scn.robot.start, dtype=float))
        except ValueError as exc:
            raise ConfigError(f"world: {exc}") from None
    interaction = social.interaction() if social is not None else None
    planner = (build_planner(scn.planner, world.segments, robot, scn.dt, personal, interaction,
                             autonomous=scn.mode == "autonomous")
               if scn.planner is not None else None)
    return Setup(scn, world, robot, cams, models, ctrl, door, laser, personal, interaction, intention, planner,
                 load_replay(scn, base, robot.footprint))


def run_variant(scenario: str | Path, controller: dict | None = None, user: dict | None = None,
                robot: dict | None = None, seed: int | None = None) -> Run:
    """Run a scenario with some of its sections overridden: ``controller`` keys are merged
    into the scenario's controller overrides, ``user`` and ``robot`` replace fields of those
    sections (for comparisons and tests: printed laws, other users, other cameras)."""
    scn, base = load_scenario(scenario)
    update: dict = {}
    if controller:
        update["controller"] = {**scn.controller, **controller}
    if user:
        update["user"] = scn.user.model_copy(update=user)
    if robot:
        update["robot"] = scn.robot.model_copy(update=robot)
    if seed is not None:
        update["seed"] = seed
    return simulate(prepare(scn.model_copy(update=update), base))


def clearances(setup: Setup, pose: Array) -> tuple[float, float]:
    """Smallest footprint distance to any wall segment or doorpost, and to the task's door posts."""
    poly = footprint_world(pose, setup.robot.footprint.corners())
    d = min((polygon_segment_distance(poly, s[:2], s[2:]) for s in setup.world.segments), default=np.inf)
    posts = setup.world.doorposts()
    d = min([d] + [polygon_point_distance(poly, p) for p in posts])
    dd = min((polygon_point_distance(poly, p) for p in setup.door.posts), default=np.inf) if setup.door else np.inf
    return float(d), float(dd)


def stick_command(robot, v: Array) -> Array:
    """The robot's command for a simulated user's or the route follower's (forward, turn)
    = (v, omega): itself for the unicycle; (v, 0, omega) for the omnidirectional base, whose
    joystick map D gives forward to vx and turn to omega (qpctl.robots.Omnidirectional)."""
    return v if robot.m == 2 else np.array([v[0], 0.0, v[1]])


def observe(setup: Setup, t: float, pose: Array, v_op: Array, route=None, clearance: float | None = None) -> Observation:
    """What the controller receives: the true cameras' features (doorposts measured through
    the model's height) and, for navigation, the route follower's v_r, the laser's returns and the distance to
    danger (the footprint's clearance, as a laser would give it; ``clearance`` when the caller
    has it already). ``v_op`` is the user's (forward, turn), given to the robot through
    :func:`stick_command`."""
    corridor: CorridorFeatures = sensors.corridor_features(pose, setup.cameras["corridor"], setup.world.width)
    v_op = stick_command(setup.robot, v_op)
    if setup.scenario.task == "navigation":
        v_r = stick_command(setup.robot, route.intended(t, pose)) if route is not None else None
        d = clearances(setup, pose)[0] if clearance is None else clearance
        scan = sensors.laser_scan(pose, *setup.laser, setup.world.segments)  # the walls as they are, doors open
        return Observation(t=t, v_op=v_op, joystick_t=t, corridor=corridor, v_r=v_r, danger_distance=d,
                           obstacles=scan)
    posts = ()
    if setup.door is not None:
        role = "door_left" if setup.door.side == "left" else "door_right"
        cam, model = setup.cameras[role], setup.models[role]
        posts = tuple(
            _measured(sensors.doorpost_feature(pose, cam, p, ident=i), cam.h, model.h)
            for i, p in enumerate(setup.door.posts)
        )
    return Observation(t=t, v_op=v_op, joystick_t=t, corridor=corridor, doorposts=posts)


def _measured(f, h_true: float, h_model: float):
    """The doorpost as the controller measures it: r comes from the image row through the
    model's height, r = h / (y_P cos phi_d) (3.17), so an error on h scales r by h_model / h."""
    return replace(f, r=f.r * h_model / h_true) if f.valid else f


def door_crossed(setup: Setup, pose: Array) -> bool:
    """The chair's reference point is on the door's wall line or beyond it, between the posts:
    it is in front of the doorway (where the autonomous doorway task ends, as the thesis's
    servoing does)."""
    d = setup.door
    if d is None:
        return False
    inside = d.at - d.width / 2 <= pose[0] <= d.at + d.width / 2
    return bool(inside and _beyond(d, pose) >= 0.0)


def _beyond(d: Door, pose: Array) -> float:
    """How far the reference point is past the door's wall line, out of the corridor [m]."""
    return float(pose[1] - d.wall_y if d.side == "left" else d.wall_y - pose[1])


SETTLE_WINDOW = 2.0  # s at rest that end a group_joining run with a standing scene
THROUGH_DEPTH = 1.0  # m past the wall line: a shared-control run has gone through the door


def _finished(setup: Setup, pose: Array, crossed: bool, goal: Array) -> bool:
    if pose[0] > setup.world.length:
        return True
    if setup.planner is not None:  # a planned navigation run ends where its planner stops: at the goal
        return bool(np.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= setup.planner.config.goal_tolerance)
    if setup.door is None or not crossed:
        return False
    return setup.scenario.mode == "autonomous" or _beyond(setup.door, pose) >= THROUGH_DEPTH


def simulate(setup: Setup, tamper: Callable[[int, Observation], Observation] | None = None,
             progress: Callable[[float], None] | None = None,
             sense: Callable[[Setup, Array, Observation, Array], Observation] | None = None) -> Run:
    """Run the scenario; ``tamper`` may replace an observation (fault-injection tests);
    ``sense(setup, pose, obs, u_sent)`` may replace the exact features by measured ones
    (features extracted from images rendered at the true pose, scripts/closed_loop_perception.py);
    ``u_sent`` is the command sent on the previous tick (zero at the start), held over dt since
    the previous frame: what odometry knows of the motion between the two frames."""
    scn = setup.scenario
    rng = np.random.default_rng(scn.seed)
    goal = np.array(scn.user.goal if scn.user.goal is not None else (setup.world.length - 2.0, 0.0))
    path = user_route(scn, goal)
    user = make_user(scn.user.model, scn.user.params, goal, rng, scn.duration, path, scn.dt)
    # the robot's own route follower: v_r of (7.7) for navigation, unless the intention or a planner plans it
    route = IdealUser(goal=goal, route=path) if setup.intention is None and setup.planner is None else None
    planning = (PlannerLoop(setup.planner, goal, np.random.default_rng([scn.seed, PLANNER_STREAM]))
                if setup.planner is not None else None)
    ctrl = SharedController(setup.controller, setup.robot)
    pose = np.array(scn.robot.start, dtype=float)
    n = int(round(scn.duration / scn.dt))
    rows: dict[str, list] = {c: [] for c in COLUMNS}
    u_prev = np.zeros(setup.robot.m)
    crossed = False
    stick = SpringJoystick(u_scale=setup.controller.force.u_scale)
    force = np.zeros(2)
    scene = (GroupScene.from_world(scn.world.people, scn.world.groups, *setup.laser, setup.robot.footprint,
                                   setup.personal, setup.world.segments, setup.replay) if setup.people else None)
    joining = scn.task == "group_joining"
    outline = footprint_outline(setup.robot.footprint, 0.05)
    intent = (IntentionLoop(setup.intention, np.random.default_rng([scn.seed, INTENT_STREAM]),
                            scene.crowd if scene is not None else None, pose, planning=planning)
              if setup.intention is not None else None)
    if intent is not None:
        rows.update({c: [] for c in INTENT_COLUMNS})
    # a standing crowd's social spaces are the same every tick: built once
    standing = scene is not None and not scene.crowd.moving
    social = None
    for k in range(n + 1):
        t = k * scn.dt
        v_int = user.intended(t, pose)
        v_cmd, v_f = user.command(v_int, t), None
        if scn.user.haptic != "none":
            # the hand holds the stick where it means to; last tick's force moves it (4.8)
            v_cmd, v_f = stick.command(stick.intended_for(v_cmd), force)
        clear, door_clear = clearances(setup, pose)
        obs = observe(setup, t, pose, v_cmd, route, clear)
        if scene is not None and joining:
            obs = replace(obs, **scene.observation(t, pose))
        elif scene is not None:
            if social is None or not standing:
                social = crowd_scene(scene.crowd, setup.personal, setup.interaction)
            obs = _with_people(obs, scene, social, t, pose, outline)
        planner_faults: tuple[str, ...] = ()
        if planning is not None and intent is None:
            reference, planner_faults = planning.step(k, t, pose, u_prev, social)
            obs = replace(obs, reference=reference)
        if intent is not None:  # with a planner block, the planner plans toward the predicted goal
            predicted = intent.step(t, pose, obs.v_op, social, k, u_prev)
            obs, planner_faults = replace(obs, reference=predicted.reference), predicted.faults
            for c, v in predicted.row().items():
                rows[c].append(v)
        if sense is not None:
            obs = sense(setup, pose, obs, u_prev)
        if scn.user.haptic == "passive":
            obs = replace(obs, v_f=v_f)  # (4.10) removes the force's own share of the stick
        if tamper is not None:
            obs = tamper(k, obs)
        t0 = time.perf_counter()
        cmd = ctrl.step(obs)
        step_us = (time.perf_counter() - t0) * 1e6
        if planner_faults:
            cmd = replace(cmd, faults=cmd.faults + planner_faults)
        violation = not setup.robot.level0(pose, u_prev, scn.dt).contains(cmd.u, tol=1e-9)
        _record(rows, t, pose, obs, cmd, v_int, clear, door_clear, violation, step_us, _true_r(setup, pose))
        if scene is not None and joining:
            scene.record(t, pose, cmd.u, obs.group)
            if scene.settled(SETTLE_WINDOW, scn.dt):
                break
        elif scene is not None:
            scene.record_social(t, pose)
        crossed = crossed or door_crossed(setup, pose)
        if _finished(setup, pose, crossed, goal):
            break
        pose = setup.robot.integrate(pose, cmd.u, scn.dt)
        u_prev, force = cmd.u, cmd.force
        if scene is not None:
            scene.step(scn.dt, pose)
        if progress is not None:
            progress(t)
    arrays = {c: np.asarray(v) for c, v in rows.items()}
    through = crossed and (scn.mode == "autonomous" or _beyond(setup.door, pose) >= THROUGH_DEPTH)
    result = summarise(setup, arrays, goal, through)
    if scene is not None and not joining:
        arrays.update({c: np.asarray(scene.rows[c], dtype=float) for c in SOCIAL_COLUMNS})
        social_m = scene.social_metrics()
        result["metrics"]["collisions"] += social_m["people_collisions"]
        result["metrics"].update(social_m)
    elif scene is not None:
        arrays.update({c: np.asarray(scene.rows[c], dtype=float) for c in GROUP_COLUMNS})
        group = scene.metrics()
        result["metrics"]["collisions"] += group["people_collisions"]
        result["metrics"]["reached_goal"] = group["joined"]  # the goal of group_joining: the meeting pose
        result["metrics"]["time_to_goal"] = group["time_to_join"]
        result["metrics"].update(group)
    return Run(setup, arrays, result)


def _with_people(obs: Observation, scene: GroupScene, social, t: float, pose: Array, outline: Array) -> Observation:
    """A navigation run with people: the controller gets the people the laser sees, and d_A of
    (7.8) is the nearer of the walls and the social spaces (7.2.3: the closest place that is an
    obstacle or part of a personal or interaction space)."""
    d = min(obs.danger_distance, social_clearance(social, pose, outline))
    return replace(obs, people=scene.people_seen(t, pose), danger_distance=d)


def user_route(scn: Scenario, goal: Array) -> Array | None:
    """The polyline the simulated user (and the route follower) pursues: the start, the
    scenario's ``user.route`` waypoints and the goal; None without waypoints (the centre line)."""
    if not scn.user.route:
        return None
    return np.vstack([np.asarray(scn.robot.start[:2], dtype=float), np.asarray(scn.user.route, dtype=float), goal[:2]])


def _true_r(setup: Setup, pose: Array) -> float:
    """True distance from the door camera to the task door's near post, r of (3.15a)."""
    if setup.door is None:
        return np.nan
    cam = setup.cameras["door_left" if setup.door.side == "left" else "door_right"]
    c = cam.world_pose(pose)
    return float(np.hypot(*(setup.door.posts[0] - c[:2])))


def _record(rows, t, pose, obs: Observation, cmd: Command, v_int, clear, door_clear, violation, step_us,
            r_true) -> None:
    f = obs.corridor
    d = cmd.diagnostics
    vals = dict(
        # (v, omega) are the first and last components: (v, omega) or (vx, vy, omega)
        t=t, x=pose[0], y=pose[1], theta=pose[2], v=cmd.u[0], vy=cmd.u[1] if cmd.u.size == 3 else 0.0, omega=cmd.u[-1],
        v_op=cmd.v_op[0], omega_op=cmd.v_op[-1], v_op_raw=obs.v_op[0], omega_op_raw=obs.v_op[-1], v_int=v_int[0],
        omega_int=v_int[1], alpha_v=cmd.assist[0], alpha_omega=cmd.assist[-1], v_blend=cmd.u_blend[0],
        omega_blend=cmd.u_blend[-1],
        x_f=f.x_f if f is not None and f.valid else np.nan, theta_m=f.theta_m if f is not None and f.valid else np.nan,
        h_xf=d.get("h_xf", 0.0), h_theta_m=d.get("h_theta_m", 0.0), phi_d=d.get("phi_d", np.nan), phi_error=d.get("phi_error", np.nan),
        r=d.get("r", np.nan), phi_star=d.get("phi_star", np.nan), alpha=d.get("alpha", 0.0),
        alpha_I=d.get("alpha_I", 0.0), alpha_L=d.get("alpha_L", 0.0), circular=d.get("circular", 0.0), r_true=r_true, f_x=cmd.force[0], f_y=cmd.force[1],
        clearance=clear, door_clearance=door_clear, clamped=float(cmd.clamped), bound_violation=float(violation),
        step_us=step_us, qp_us=d.get("solve_us", np.nan), faults=";".join(cmd.faults),
    )
    for c in COLUMNS:
        rows[c].append(vals[c])
