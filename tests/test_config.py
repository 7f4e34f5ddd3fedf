"""Configuration without the simulator (ControllerConfig.for_robot, qpctl.corridor_limits), the one
source of each default, and the package's config files (sim/configs, named scenarios)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from planners.social_costs import InteractionSpace, PersonalSpace
from qpctl.sharing import DoorwayAssistParams
from qpctl.controller import DOORPOST_CLEARANCE, ControllerConfig, CorridorAssist, Interval
from qpctl.corridor_limits import CorridorMargins, hard_margins, theta_m_limits
from qpctl.frames import Mount
from qpctl.haptics import ForceParams
from qpctl.laws import (CorridorLawGains, DoorwayLawParams, GroupJoiningParams, GroupOrbitParams, GroupStackParams,
                        SocialConstraintParams)
from qpctl.mpc import MPCParams
from qpctl.robots import Footprint
from sim import config as sc

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = sc.SCENARIOS / "assisted_corridor_drift.yaml"


def _yaml(*parts: str) -> dict:
    return yaml.safe_load((sc.CONFIGS.joinpath(*parts)).read_text())


def _sim_config(path: Path = DEFAULT_SCENARIO) -> ControllerConfig:
    scn, base = sc.load_scenario(path)
    robot, _, models = sc.load_robot(scn.robot, base)
    return sc.load_controller(scn, base, robot, models)


def _camera(fx: float, width: int = 808, **extrinsics) -> Mount:
    """A camera's mount as sim.config.CameraSpec makes it: fov from the intrinsics."""
    return Mount(**extrinsics, fov=float(2 * np.arctan(width / (2 * fx))))


# -- 1. a ControllerConfig built in code -------------------------------------------------------
def test_for_robot_equals_the_config_sim_builds_for_the_default_scenario_field_by_field():
    # the default wheelchair in code: the footprint, the cameras of 4.1.5 / 3.4.1 and the laser
    # of 7.3.2 with the numbers of sim/configs (robots/wheelchair.yaml, cameras/, sensors/)
    code = ControllerConfig.for_robot(
        Footprint(1.2, 0.7, 0.35),
        corridor_mount=_camera(440.9, l=0.4, w=0.32, h=0.8, theta=0.0),
        door_mount=_camera(339.0, l=0.0, w=-0.32, h=0.5, theta=-0.88),
        corridor_width=1.8,
        laser=Mount(l=0.8, w=0.0, h=0.35, theta=0.0, fov=float(np.deg2rad(240.0))),
        task="corridor_following", mode="analytic", dt=0.05,
    )
    sim = _sim_config()
    for f in dataclasses.fields(ControllerConfig):
        assert getattr(code, f.name) == getattr(sim, f.name), f.name
    assert code == sim
    # what for_robot computed
    a = code.corridor_assist
    assert a.width == 1.8 and a.theta_m == Interval(*theta_m_limits(1.8, code.corridor_mount, Footprint()))
    assert code.doorway_law.min_radius == pytest.approx(0.7 / 2 + DOORPOST_CLEARANCE)
    assert code.theta_m_star is not None and code.group.stack.fov == code.group.laser.fov


@pytest.mark.parametrize("task, mode, refused", [("corridor_following", "analytic", True),
                                                  ("doorway_passing", "analytic", True),
                                                  ("navigation", "qp", False), ("group_joining", "qp", False)])
def test_a_corridor_too_narrow_for_the_theta_m_margins_refuses_only_the_tasks_that_keep_theta_m(task, mode, refused):
    """A 1.5 m corridor leaves the default chair no safe theta_m interval (4.11)-(4.12): that is
    a reason to refuse corridor following, not a navigation run through a door of that corridor
    (its modes never read theta_m; the door evaluation of Risk-RRT met the refusal)."""
    build = lambda: ControllerConfig.for_robot(Footprint(), corridor_mount=_camera(440.9, l=0.4, w=0.32, h=0.8),  # noqa: E731
                                               door_mount=_camera(339.0, l=0.0, w=-0.32, h=0.5, theta=-0.88),
                                               corridor_width=1.5, task=task, mode=mode)
    if refused:
        with pytest.raises(ValueError, match="no safe theta_m interval"):
            build()
    else:
        assert build().corridor_assist.width == 1.5


def test_for_robot_keeps_what_it_is_given():
    fp, cam = Footprint(), Mount(l=0.4, w=0.32, h=0.8)
    tm = Interval(-0.8, -0.55, -0.2, 0.3)
    cfg = ControllerConfig.for_robot(fp, cam, Mount(), 2.4, theta_m=tm, theta_m_star=0.1,
                                     corridor_assist=CorridorAssist(lam=0.5),
                                     doorway_law=DoorwayLawParams(min_radius=0.3), doorpost_clearance=None)
    assert cfg.corridor_assist.theta_m == tm and cfg.corridor_assist.width == 2.4 and cfg.corridor_assist.lam == 0.5
    assert cfg.theta_m_star == 0.1 and cfg.doorway_law.min_radius == 0.3
    assert cfg.group == GroupJoiningParams()  # no laser: the dataclass's default
    wide = ControllerConfig.for_robot(fp, cam, Mount(), 2.4)
    assert wide.corridor_assist.theta_m == Interval(*theta_m_limits(2.4, cam, fp))
    with pytest.raises(ValueError, match="mode"):
        ControllerConfig.for_robot(fp, cam, Mount(), 1.8, mode="qp_doorway")


def test_theta_m_limits_are_4_11_4_12_with_denominators_2h():
    cam = Mount(l=0.4, w=0.32, h=0.8)
    printed = CorridorMargins(margin_left=0.15, margin_right=0.60, margin_act=0.30, margins_from_footprint=False)
    lo, lo_s, hi_s, hi = theta_m_limits(1.8, cam, Footprint(), printed)
    two_h = 1.6
    assert hi == pytest.approx(math.atan((1.8 - 1.2) / two_h))           # (4.11)
    assert hi_s == pytest.approx(math.atan((1.8 - 1.2 - 0.6) / two_h))
    assert lo == pytest.approx(math.atan((0.3 - 1.8) / two_h))           # (4.12)
    assert lo_s == pytest.approx(math.atan((0.3 + 0.6 - 1.8) / two_h))
    # from the footprint: camera to the footprint's side, plus the front corner's sweep
    fp = Footprint(1.2, 0.7, 0.35)
    sweep = 0.85 * math.sin(0.3)
    assert hard_margins(cam, fp) == pytest.approx((0.35 - 0.32 + sweep, 0.35 + 0.32 + sweep))
    with pytest.raises(ValueError, match="no safe theta_m interval"):
        theta_m_limits(1.2, cam, fp)


def test_sim_config_has_no_copy_of_the_limits():
    assert not hasattr(sc, "theta_m_interval")
    assert Path(sc.__file__).read_text().count("arctan") == 1  # CameraSpec's fov, nothing of (4.11)-(4.12)


def test_a_narrow_corridor_is_a_config_error():
    scn, base = sc.load_scenario(DEFAULT_SCENARIO)
    scn = sc.validate(sc.Scenario, {**scn.model_dump(), "world": {"corridor": {"width": 1.2}}}, "x")
    robot, _, models = sc.load_robot(scn.robot, base)
    with pytest.raises(sc.ConfigError, match="no safe theta_m interval in a 1.2 m corridor"):
        sc.load_controller(scn, base, robot, models)


# -- 2. one source of each default -------------------------------------------------------------
def _norm(v):
    return tuple(_norm(x) for x in v) if isinstance(v, (list, tuple)) else v


def _assert_matches(data: dict, obj, where: str) -> None:
    """Every key of the YAML mapping ``data`` equals the same-named attribute of ``obj``."""
    for key, value in data.items():
        ours = getattr(obj, key)
        if isinstance(value, dict):
            _assert_matches(value, ours, f"{where}.{key}")
        else:
            assert _norm(value) == _norm(ours), f"{where}.{key}: YAML {value!r}, default {ours!r}"


def test_controller_yaml_equals_the_dataclass_defaults():
    data = _yaml("controllers", "default.yaml")
    spec = sc.ControllerSpec()
    defaults = {
        "corridor_law": CorridorLawGains(), "doorway_law": DoorwayLawParams(),
        "doorway_assist": DoorwayAssistParams(), "force": ForceParams(), "mpc": MPCParams(),
    }
    group = data.pop("group_joining")
    for key, value in data.items():
        if key in defaults:
            _assert_matches(value, defaults[key], key)
        elif key == "corridor_assist":
            margins = {k: value.pop(k) for k in list(value) if k in CorridorMargins.__dataclass_fields__}
            _assert_matches(margins, CorridorMargins(), key)
            value["x_f"] = Interval(**value["x_f"])
            _assert_matches(value, CorridorAssist(), key)
        elif key == "danger":
            assert tuple(value) == (ControllerConfig.danger_min, ControllerConfig.danger_max)
        elif key == "doorpost_clearance":
            assert value == DOORPOST_CLEARANCE
        else:
            assert _norm(value) == _norm(getattr(ControllerConfig, key)), key
    g = GroupJoiningParams()
    assert group["law"] == g.law and group["reactive"] == g.reactive
    assert group["lam"] == GroupOrbitParams().lam == GroupStackParams().lam
    _assert_matches(group["orbit"], g.orbit, "group_joining.orbit")
    _assert_matches(group["stack"], g.stack, "group_joining.stack")
    _assert_matches(group["social"], SocialConstraintParams(), "group_joining.social")
    # and the specs read their defaults from the same dataclasses
    assert spec.corridor_assist.margins() == CorridorMargins()
    assert MPCParams(**spec.mpc.model_dump()) == MPCParams()
    assert Interval(**spec.corridor_assist.x_f.model_dump()) == CorridorAssist().x_f
    for key in ("joystick_timeout", "fade_time", "reference_max_age", "v_star", "printed_laws", "fov_fade", "solver",
                "wall_safe", "wall_gamma", "obstacle_memory", "wall_danger", "theta_m_star"):
        assert getattr(spec, key) == getattr(ControllerConfig, key), key


def test_robot_sensor_and_social_yaml_equal_the_defaults():
    robot = _yaml("robots", "wheelchair.yaml")
    assert Footprint(**robot["footprint"]) == Footprint()
    assert sc.LimitsSpec(**robot["limits"]) == sc.LimitsSpec()
    laser = sc.LaserSpec(**_yaml("sensors", "laser.yaml"))
    assert laser == sc.LaserSpec() and laser.mount() == GroupJoiningParams().laser
    social = sc.validate(sc.SocialSpec, _yaml("social.yaml"), "social")
    assert social == sc.SocialSpec()
    assert social.personal() == PersonalSpace() and social.interaction() == InteractionSpace()
    # the controller's default cameras are the camera files' (fov from the intrinsics, to 0.01 deg)
    for name, mount in (("corridor_4_1_5.yaml", ControllerConfig.corridor_mount),
                        ("door_right_3_4_1.yaml", ControllerConfig.door_mount)):
        cam = sc.CameraSpec(**_yaml("cameras", name)).mount()
        assert (cam.l, cam.w, cam.h, cam.theta) == (mount.l, mount.w, mount.h, mount.theta), name
        assert cam.fov == pytest.approx(mount.fov, abs=np.deg2rad(0.01)), name


# -- 3. the config files are package data -------------------------------------------------------
def test_configs_live_in_the_sim_package_and_the_checkout_links_them():
    assert sc.CONFIGS == Path(sc.__file__).resolve().parent / "configs"
    assert (REPO / "configs" / "scenarios" / "assisted_corridor_drift.yaml").resolve() == DEFAULT_SCENARIO.resolve()
    assert "assisted_corridor_drift" in sc.builtin_scenarios()


def test_a_scenario_is_found_by_name_or_by_its_package_path_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ref, _ = sc.load_scenario(DEFAULT_SCENARIO)
    for name in ("assisted_corridor_drift", "assisted_corridor_drift.yaml",
                 "configs/scenarios/assisted_corridor_drift.yaml"):
        scn, base = sc.load_scenario(name)
        assert scn == ref and base == DEFAULT_SCENARIO.resolve().parent, name
        robot, _, _ = sc.load_robot(scn.robot, base)  # robot.config: configs/robots/... resolves too
        assert robot.footprint == Footprint()
    # a file in the working directory wins over a built-in scenario of the same name
    (tmp_path / "assisted_corridor_drift").write_text("name: mine\n")
    assert sc.load_scenario("assisted_corridor_drift")[0].name == "mine"
    with pytest.raises(sc.ConfigError, match="no built-in scenario of that name .*assisted_corridor_drift"):
        sc.load_scenario("no_such_scenario")


def test_configs_list_the_modes_of_the_registry():
    """configs/modes.yaml is what `python -m qpctl.modes` prints: the registry, never stale."""
    import subprocess
    import sys

    from sim.config import CONFIGS

    text = (CONFIGS / "modes.yaml").read_text()
    printed = subprocess.run([sys.executable, "-m", "qpctl.modes"], capture_output=True, text=True, check=True).stdout
    assert text == printed
    from qpctl.modes import TASK_MODES, catalogue

    listed = yaml.safe_load(text)
    assert listed == catalogue() and {t: tuple(m) for t, m in listed.items()} == TASK_MODES
