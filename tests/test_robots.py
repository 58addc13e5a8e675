"""Arms from URDF or MJCF (wbc.setup, wbc.robots): both engines, the scene, the scenarios.

The named robots come from ``example-robot-data`` (a test extra); every
number judged comes from MuJoCo (poses, forces, the scenario metrics).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from test_model import ATOL, full_mass_matrix, states, symmetric

from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.robots import ROBOTS, example_robot_data
from wbc.scenario import load_scenario
from wbc.setup import Arm, Box, PadMount, Table, build_setup
from wbc.sim_contacts import FRICTION_TIMECONST
from wbc.tools.cli import main
from wbc.world import MujocoWorld

try:
    example_robot_data()
except ConfigurationError:  # a data-only package: nothing to import
    pytest.skip("needs the example-robot-data package", allow_module_level=True)

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: The arms judged here besides the capsule Panda (6 and 7 DoF, three makers).
ARMS = ("ur5", "xarm7", "panda")
#: A base turned and lifted off the floor: yaw 90° and 0.2 rad of roll, 5 cm up.
TURNED_BASE = ((0.05, 0.5, 0.05), (0.2, 0.0, -np.pi / 2))


def pair(name: str, **kwargs) -> RobotModel:
    return build_setup(
        [
            Arm(name, "left_", base=((0.0, 0.42, 0.0), (0.0, 0.0, 0.0))),
            Arm(name, "right_", base=((0.0, -0.42, 0.0), (0.0, 0.0, 0.0))),
        ],
        **kwargs,
    )


@pytest.fixture(scope="module", params=ARMS)
def named(request: pytest.FixtureRequest) -> tuple[str, RobotModel]:
    return request.param, pair(request.param)


# ---------------------------------------------------------------- both engines


def test_mass_matrix_and_bias_match_mujoco(named: tuple[str, RobotModel]) -> None:
    """``M`` and ``h`` of the Pinocchio model read from the compiled scene equal
    MuJoCo's at random states (arms anywhere in their limits, box anywhere)."""
    setup = named[1]
    cm = setup.coordinates
    data = setup.model.createData()
    for d, q, v in states(setup, n=4):
        T = cm.velocity_map(q, setup.mj_model.nv)
        M = symmetric(pin.crba(setup.model, data, q))
        np.testing.assert_allclose(M, T.T @ full_mass_matrix(setup, d) @ T, rtol=0, atol=ATOL)
        h = pin.nonLinearEffects(setup.model, data, q, v)
        np.testing.assert_allclose(
            h[cm.joint_v_pin], d.qfrc_bias[cm.joint_dof_mj], rtol=0, atol=ATOL
        )


def test_pads_sit_at_their_flanges(named: tuple[str, RobotModel]) -> None:
    """Each pad body hangs from the arm's flange; the pad site is ``pad_offset``
    along the flange's z axis, in MuJoCo and in Pinocchio."""
    name, setup = named
    robot = ROBOTS[name]
    m = setup.mj_model
    data = setup.model.createData()
    for d, q, _ in states(setup, n=3, seed=2):
        pin.framesForwardKinematics(setup.model, data, q)
        for pad in setup.pads:
            flange = m.body(f"{pad.name}_{robot.flange}")
            assert m.body_parentid[m.body(f"{pad.name}_pad_body").id] == flange.id
            R = d.xmat[flange.id].reshape(3, 3)
            site = d.site_xpos[m.site(pad.site).id]
            np.testing.assert_allclose(
                R.T @ (site - d.xpos[flange.id]), [0, 0, robot.pad_offset], atol=1e-12
            )
            np.testing.assert_allclose(data.oMf[pad.frame_id].translation, site, atol=1e-12)
            np.testing.assert_allclose(
                data.oMf[pad.frame_id].rotation,
                d.site_xmat[m.site(pad.site).id].reshape(3, 3),
                atol=1e-12,
            )


def test_each_pad_of_a_built_setup_sticks_to_the_box(named: tuple[str, RobotModel]) -> None:
    """build_setup's scene gets the sticking pad–box pairs (wbc.sim_contacts)."""
    _, setup = named
    m = setup.mj_model
    box = m.geom("box").id
    pads = {m.geom(pad.geom).id for pad in setup.pads}
    assert m.npair == len(pads)
    assert {int(g) for g in m.pair_geom1} | {int(g) for g in m.pair_geom2} == pads | {box}
    np.testing.assert_array_equal(m.pair_solreffriction[:, 0], FRICTION_TIMECONST)


def test_turned_base_places_the_arm() -> None:
    """MuJoCo puts the arm's root link at ``T_world_base``."""
    robot = build_setup([Arm("ur5", "a_", base=TURNED_BASE)], box=None, table=None)
    d = mujoco.MjData(robot.mj_model)
    mujoco.mj_forward(robot.mj_model, d)
    base = Arm("ur5", "a_", base=TURNED_BASE).base_pose
    body = robot.mj_model.body("a_base_link").id
    np.testing.assert_allclose(d.xpos[body], base.translation, atol=1e-12)
    np.testing.assert_allclose(d.xmat[body].reshape(3, 3), base.rotation, atol=1e-12)


def test_limits_come_from_the_description() -> None:
    """Torque limits from the URDF efforts, velocity limits from the URDF too
    (Panda: 87 N·m and 2.175 rad/s on joints 1-4, 12 N·m and 2.61 rad/s on 5-7)."""
    robot = pair("panda", box=None, table=None)
    np.testing.assert_array_equal(robot.torque_limit, ([87.0] * 4 + [12.0] * 3) * 2)
    np.testing.assert_array_equal(robot.velocity_limit, ([2.175] * 4 + [2.61] * 3) * 2)
    assert robot.na == 14 and "left_panda_finger_joint1" not in robot.model.names


def test_mjcf_and_urdf_arms_mix() -> None:
    """An MJCF arm (with its own motors and velocity limits) beside a URDF arm."""
    robot = build_setup(
        [
            Arm(ASSETS / "panda.xml", "left_", base=((0, 0.42, 0), (0, 0, 0)), flange="hand"),
            Arm("ur5", "right_", base=((0, -0.42, 0), (0, 0, 0))),
        ]
    )
    assert robot.na == 13
    np.testing.assert_array_equal(robot.velocity_limit[:7], [2.175] * 4 + [2.61] * 3)
    np.testing.assert_array_equal(robot.torque_limit[7:], [150.0] * 3 + [28.0] * 3)


def test_three_arms_four_pads_feel_their_weight() -> None:
    """Three arms of three makers, one with two pads side by side. Holding the
    arms still with Pinocchio's gravity torques (box and table away), MuJoCo
    accelerates nothing and each pad's F/T sensor reads the pad's own weight,
    ``m g`` along world ``-z`` expressed in the pad frame."""
    small = {"half_length": 0.02, "half_width": 0.02, "mass": 0.05}
    arms = [
        Arm("ur5", "a_", base=((0.0, 0.6, 0.0), (0.0, 0.0, 0.0))),
        Arm("xarm7", "b_", base=((0.0, -0.6, 0.0), (0.0, 0.0, 0.0))),
        Arm("panda", "c_", base=((0.8, 0.0, 0.0), (0.0, 0.0, np.pi)),
            pads=[PadMount("c_one", position=(0.03, 0, 0.1), **small),
                  PadMount("c_two", position=(-0.03, 0, 0.1), **small)]),
    ]  # fmt: skip
    robot = build_setup(arms, box=None, table=None)
    assert [p.name for p in robot.pads] == ["a", "b", "c_one", "c_two"]
    world = MujocoWorld(robot)
    q = robot.neutral()
    q[robot.actuated_q] = np.clip(0.3, robot.model.lowerPositionLimit[robot.actuated_q],
                                  robot.model.upperPositionLimit[robot.actuated_q])  # fmt: skip
    world.reset(q)
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    world.write(g[robot.actuated_v])
    mujoco.mj_forward(world.model, world.data)
    assert np.abs(world.data.qacc).max() < 1e-9
    wrenches = world.read().wrenches
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for pad, wrench in zip(robot.pads, wrenches, strict=True):
        mass = world.model.body_mass[world.model.body(f"{pad.name}_pad_body").id]
        weight_in_pad = data.oMf[pad.frame_id].rotation.T @ np.array([0.0, 0.0, -9.81 * mass])
        # the sensor reads the force from the flange on the pad: minus its weight
        np.testing.assert_allclose(-wrench[:3], weight_in_pad, atol=1e-9)


def test_gear_order_and_asymmetric_ctrlrange() -> None:
    """Motors in reverse order, one with gear 2 and ctrlrange (-30, 75): its
    limit is 2·30 N·m, and the torque MuJoCo applies to each joint is the one
    written for it."""

    def edit(spec: mujoco.MjSpec) -> None:
        motors = [(a.name, a.target, list(a.ctrlrange)) for a in spec.actuators]
        for a in list(spec.actuators):
            spec.delete(a)
        for name, target, ctrl in reversed(motors):
            spec.add_actuator(name=name, target=target, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                              ctrlrange=ctrl, ctrllimited=True)  # fmt: skip
        geared = spec.actuator("left_elbow_joint")
        geared.gear = [2.0, 0, 0, 0, 0, 0]
        geared.ctrlrange = [-30.0, 75.0]

    robot = build_setup([Arm("ur5", "left_")], box=None, table=None, edit=edit)
    m = robot.mj_model
    assert m.actuator(robot.actuator_ids[0]).name == "left_wrist_3_joint"
    k = list(robot.actuator_ids).index(m.actuator("left_elbow_joint").id)
    assert robot.torque_limit[k] == 60.0
    world = MujocoWorld(robot)
    tau = np.linspace(-5.0, 7.0, robot.na)
    world.write(tau)
    mujoco.mj_forward(m, world.data)
    dofs = [m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in robot.actuator_ids]
    np.testing.assert_allclose(world.data.qfrc_actuator[dofs], tau, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("arm", "message"),
    [
        (Arm("nonexistent.urdf", "a_", flange="tool0"), "neither a file nor a registered robot"),
        (Arm("ur6", "a_"), "neither a file nor a registered robot"),
        (Arm("ur5", "a_", flange="hand"), "flange 'hand' is not a body"),
        (Arm(ASSETS / "panda.xml", "a_"), "give the flange body"),
    ],
)
def test_bad_arms_raise_one_line_errors(arm: Arm, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message) as info:
        build_setup([arm])
    assert "\n" not in str(info.value)


def test_bad_arm_values_raise() -> None:
    with pytest.raises(ConfigurationError, match="prefix 'a-' must be"):
        Arm("ur5", "a-")
    with pytest.raises(ConfigurationError, match="must be .xyz, rpy."):
        Arm("ur5", "a_", base=((0, 0), (0, 0, 0)))
    with pytest.raises(ConfigurationError, match="half_length=0.0 must be in"):
        PadMount("p", half_length=0.0)
    with pytest.raises(ConfigurationError, match="box mass=0.0 kg must be > 0"):
        Box(mass=0.0)
    with pytest.raises(ConfigurationError, match=r"table half_size=\(0.2, 0.3, -1.0\) must be"):
        Table(half_size=(0.2, 0.3, -1.0))
    with pytest.raises(ConfigurationError, match="prefixes .* must be distinct"):
        build_setup([Arm("ur5", "a_"), Arm("ur5", "a_")])


def test_unknown_robot_parameter_is_one_line() -> None:
    with pytest.raises(ConfigurationError, match="'kuka' is neither a file") as info:
        load_scenario("lift")(robot="kuka").build_robot()  # refused when built, at the latest
    assert "\n" not in str(info.value)


def test_wbc_list_shows_the_robots(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("panda_capsule", *ROBOTS):
        assert f"\n    {name} " in out


# ---------------------------------------------------------------- the scenarios


def failing(result) -> list[str]:
    return [f"{m.name}={m.value:.4g} (bound {m.comparison} {m.bound:.4g})"
            for m in result.metrics if not m.ok]  # fmt: skip


@pytest.mark.parametrize("scenario", ["lift", "push"])
@pytest.mark.parametrize("name", ARMS)
def test_scenarios_pass_with_the_arms(scenario: str, name: str) -> None:
    """Every metric of lift and push (MuJoCo-measured) with two of each arm, on
    the default schedules (a faster circle or shorter pushes are not settled
    enough for the tank floor and the rendered rotational stiffness)."""
    result = load_scenario(scenario)(robot=name).run()
    assert not failing(result), failing(result)
    assert len(result.metrics) >= 12


def test_own_robot_example_lifts_with_a_turned_and_offset_base() -> None:
    """``examples/own_robot.py`` (the README's section): a UR5 by name beside an
    xArm7 from its URDF file, whose base is turned (yaw 90°, roll −0.2 rad) and
    offset (5 cm up and forward); every lift metric passes."""
    spec = importlib.util.spec_from_file_location("own_robot", EXAMPLES / "own_robot.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    arms = module.MixedLift().arms()
    assert str(arms[1].description).endswith(".urdf") and arms[1].base_pose.translation[2] > 0
    result = module.MixedLift().run()
    assert not failing(result), failing(result)
