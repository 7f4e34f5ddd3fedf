"""Plugging in: a planner the library does not know drives the ``qp`` mode (README, "Plugging in
a planner"). The example below is the README's, line for line between the markers."""

from __future__ import annotations

import numpy as np


def test_a_planner_of_ones_own_drives_the_qp_mode():
    # -- README example: begin
    import numpy as np
    from qpctl.controller import ControllerConfig, Observation, SharedController
    from qpctl.references import TimedPlan, TrackedPlan
    from qpctl.robots import Unicycle

    class StraightTo:  # its own class: no subclass of anything in the library
        def plan(self, state, goal, snapshot, budget):
            heading = np.arctan2(goal[1] - state[1], goal[0] - state[0]) - state[2]
            u = np.array([0.3, 1.5 * np.arctan2(np.sin(heading), np.cos(heading))])
            return TimedPlan(t0=snapshot["t"], dt=0.1, commands=np.tile(u, (5, 1)), confidence=0.9)

    planner, tracked, robot = StraightTo(), TrackedPlan(), Unicycle()
    ctrl = SharedController(ControllerConfig(task="navigation", mode="qp"), reference=tracked)
    pose, goal = np.zeros(3), np.array([3.0, 1.0])
    for k in range(200):
        t = 0.05 * k
        if k % 2 == 0:  # the planner runs at 10 Hz under the 20 Hz loop
            tracked.plan = planner.plan(pose, goal, {"t": t}, budget=0.02)
        cmd = ctrl.step(Observation(t=t, v_op=np.array([0.3, 0.0]), joystick_t=t, danger_distance=0.4))
        pose = robot.integrate(pose, cmd.u, 0.05)
    # -- README example: end
    assert not cmd.faults
    assert np.hypot(*(pose[:2] - goal)) < 0.3  # near danger (A = P_g), the plan took the chair there


def test_the_readme_shows_this_example():
    from pathlib import Path

    src = Path(__file__).read_text().split("# -- README example: begin\n")[1].split("    # -- README example: end")[0]
    example = "\n".join(line[4:] for line in src.splitlines())
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert example.strip() in readme


def test_library_planners_are_planners_and_their_plans_drive_the_controller():
    from planners.base import Planner
    from planners.goto import GoToGoal
    from planners.servo import CorridorLaw, DoorwayLaw, GroupLaw
    from qpctl.controller import ControllerConfig, Observation, SharedController
    from qpctl.features.corridor import CorridorFeatures
    from qpctl.references import TrackedPlan

    for p in (GoToGoal(), CorridorLaw(), DoorwayLaw(), GroupLaw()):
        assert isinstance(p, Planner)
    obs = Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, corridor=CorridorFeatures(x_f=0.2, theta_m=-0.3))
    law = CorridorLaw().plan(None, None, obs, 0.01)
    assert law.commands.shape == (1, 2) and law.commands[0, 0] == ControllerConfig().v_star
    tracked = TrackedPlan(GoToGoal().plan(np.zeros(3), np.array([2.0, 0.0]), {"t": 0.0}, 0.01))
    ctrl = SharedController(ControllerConfig(task="navigation", mode="autonomous"), reference=tracked)
    cmd = ctrl.step(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, danger_distance=1.0))
    np.testing.assert_allclose(cmd.u_blend, tracked.plan.commands[0])


def test_other_robots_run_the_qp_linear_and_guideline_sharing():
    # -- README example (other robots): begin
    import numpy as np
    from qpctl.controller import ControllerConfig, Observation, SharedController
    from qpctl.references import FromCallable
    from qpctl.robots import Omnidirectional, PlanarArm

    def base_to_goal(tick):  # a controller of one's own: body twist toward (2, 1), facing +y
        x, y, th = tick.state
        c, s = np.cos(th), np.sin(th)
        return np.array([c * (2 - x) + s * (1 - y), c * (1 - y) - s * (2 - x), np.pi / 2 - th])

    def arm_to_posture(tick):  # joint-space P control toward a posture
        return 2.0 * (np.array([0.5, -0.4, 0.3]) - tick.state)

    for robot, goal, target in ((Omnidirectional(), base_to_goal, [2, 1, np.pi / 2]),
                                (PlanarArm(), arm_to_posture, [0.5, -0.4, 0.3])):
        for mode in ("qp_linear", "qp"):  # (7.7) as one QP level; chapter 8's order
            ctrl = SharedController(ControllerConfig(task="navigation", mode=mode), robot, FromCallable(goal))
            state = np.zeros(robot.state_size)
            for k in range(300):
                t = 0.05 * k
                v_op = robot.joystick(state, (0.0, 0.0))  # the user's two axes (let go), mapped by D (8.5.1)
                cmd = ctrl.step(Observation(t=t, v_op=v_op, joystick_t=t, danger_distance=0.0, state=state))
                state = robot.integrate(state, cmd.u, 0.05)
            assert not cmd.faults and np.allclose(state, target, atol=0.02)
    # -- README example (other robots): end


def test_the_readme_shows_the_other_robots_example():
    from pathlib import Path

    marker = "# -- README example (other robots): "
    src = Path(__file__).read_text().split(marker + "begin\n")[1].split("    " + marker + "end")[0]
    example = "\n".join(line[4:] for line in src.splitlines())
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert example.strip() in readme
