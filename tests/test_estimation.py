"""The object's state estimated from the pads' kinematics (wbc.estimation)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import GraspScene

from wbc.estimation import ObjectEstimator, TrueObject, make_object_state
from wbc.exceptions import ConfigurationError, StateError
from wbc.scenario import load_scenario
from wbc.sensing import Measurement
from wbc.state import GraspContact, State

ROUND_OFF = 1e-12  # [m, rad, m/s, rad/s]: the kernels' arithmetic on unit-size numbers


def _measurement(state: State, q: np.ndarray, v: np.ndarray) -> Measurement:
    robot = state.robot
    return Measurement(0.0, q[robot.actuated_q], v[robot.actuated_v], np.zeros((0, 6)))


def _moved_joints(state: State, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The grasp configuration with every joint moved by up to 0.1 rad, random joint speeds."""
    robot, rng = state.robot, np.random.default_rng(seed)
    q, v = state.q.copy(), np.zeros(robot.nv)
    q[robot.actuated_q] += rng.uniform(-0.1, 0.1, robot.na)
    v[robot.actuated_v] = rng.uniform(-1.0, 1.0, robot.na)
    return q, v


def test_one_pad_places_the_box_exactly_where_the_grasp_holds_it(
    grasp_scene: GraspScene,
) -> None:
    """With one pad, the estimate is that pad's rigid grasp: in the State built from it
    the contact's pose drift and relative twist vanish (frames and the free-flyer's
    LOCAL velocity convention right), for arbitrary joint positions and speeds."""
    robot = grasp_scene.robot
    state = State(robot)
    state.update(grasp_scene.state.q, grasp_scene.state.v)
    state.set_grasp(["left"])
    estimator = ObjectEstimator(robot, state.T_world_object)
    for seed in range(3):
        q, v = _moved_joints(state, seed)
        state.update(*estimator.estimate(_measurement(state, q, v), state.grasp))
        assert np.abs(state.contact_error).max() < ROUND_OFF
        assert np.abs(state.contact_velocity).max() < ROUND_OFF
        # the box moved: the check is not at the grasp pose
        moved = state.T_world_object.translation - grasp_scene.state.T_world_object.translation
        assert np.linalg.norm(moved) > 1e-3


def test_two_disagreeing_pads_give_the_mean_position_and_the_geodesic_midpoint(
    grasp_scene: GraspScene,
) -> None:
    """Pad 1's grasp offset turned by 20 mrad and shifted by 1 mm: the fused pose is
    the mean of the two pads' estimates and the rotation halfway along their geodesic;
    the twist is the mean of the pads' twists moved to that origin."""
    state = grasp_scene.state
    robot = state.robot
    left, right = state.grasp
    delta = pin.SE3(pin.exp3(np.array([0.02, -0.01, 0.005])), np.array([1e-3, 0.0, -5e-4]))
    grasp = (left, GraspContact(right.pad, right.T_object_contact * delta))
    q, v = _moved_joints(state, 7)
    estimator = ObjectEstimator(robot)
    q_hat, v_hat = estimator.estimate(_measurement(state, q, v), grasp)
    # each pad's own estimate, from Pinocchio's frame kinematics
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    poses, twists = [], []
    for c in grasp:
        T_wp = data.oMf[c.pad.frame_id]
        poses.append(T_wp * c.T_object_contact.inverse())
        twists.append(pin.getFrameVelocity(model, data, c.pad.frame_id, pin.LOCAL_WORLD_ALIGNED))
    i = robot.coordinates.object_q_pin
    T_hat = pin.XYZQUATToSE3(q_hat[i : i + 7])
    p_mean = 0.5 * (poses[0].translation + poses[1].translation)
    assert np.abs(T_hat.translation - p_mean).max() < ROUND_OFF
    R0, R1 = poses[0].rotation, poses[1].rotation
    midpoint = R0 @ pin.exp3(0.5 * pin.log3(R0.T @ R1))
    assert np.abs(pin.log3(midpoint.T @ T_hat.rotation)).max() < ROUND_OFF
    assert np.linalg.norm(pin.log3(R0.T @ R1)) > 0.015  # the pads do disagree
    j = robot.coordinates.object_v_pin
    p_hat = T_hat.translation
    w = 0.5 * (twists[0].angular + twists[1].angular)
    lin = np.mean(
        [t.linear + np.cross(t.angular, p_hat - T.translation) for t, T in zip(
            twists, [data.oMf[c.pad.frame_id] for c in grasp], strict=True)],
        axis=0,
    )  # fmt: skip
    assert np.abs(v_hat[j : j + 3] - T_hat.rotation.T @ lin).max() < ROUND_OFF
    assert np.abs(v_hat[j + 3 : j + 6] - T_hat.rotation.T @ w).max() < ROUND_OFF
    # the joints are the measurement's
    assert np.array_equal(q_hat[robot.actuated_q], q[robot.actuated_q])
    assert np.array_equal(v_hat[robot.actuated_v], v[robot.actuated_v])


def test_without_a_grasp_the_box_stays_where_it_was_last_seen(grasp_scene: GraspScene) -> None:
    state = grasp_scene.state
    robot = state.robot
    T_seen = pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.3])), np.array([0.4, 0.1, 0.3]))
    estimator = ObjectEstimator(robot, T_seen)
    q, v = _moved_joints(state, 1)
    q_hat, v_hat = estimator.estimate(_measurement(state, q, v))
    i, j = robot.coordinates.object_q_pin, robot.coordinates.object_v_pin
    assert pin.XYZQUATToSE3(q_hat[i : i + 7]).isApprox(T_seen, 1e-14)
    assert np.all(v_hat[j : j + 6] == 0.0)
    # after a grasp places it, a release keeps the last estimate
    q_grasp, _ = estimator.estimate(_measurement(state, q, v), state.grasp)
    q_released, _ = estimator.estimate(_measurement(state, state.q, state.v), ())
    assert np.array_equal(q_released[i : i + 7], q_grasp[i : i + 7])


def test_a_bad_measurement_is_refused_in_one_line(grasp_scene: GraspScene) -> None:
    state = grasp_scene.state
    estimator = ObjectEstimator(state.robot)
    good = _measurement(state, state.q, state.v)
    with pytest.raises(StateError, match="measured joint q contains NaN"):
        estimator.estimate(good._replace(q=good.q * np.nan), state.grasp)
    with pytest.raises(StateError, match=r"shapes \(3,\), \(14,\); expected \(14,\)"):
        estimator.estimate(good._replace(q=good.q[:3]), state.grasp)
    with pytest.raises(ConfigurationError, match="object_state = 'guess' is not one of"):
        make_object_state("guess", grasp_scene.world)


def test_the_estimate_follows_mujoco_within_what_the_pads_slip() -> None:
    """Over a lift (squeeze, lift, part of the circle), noise-free: the estimated box
    pose and twist match MuJoCo's within the pads' slip on the box (pose) and slip rate
    (twist), both measured exactly by a State built on MuJoCo's ground truth; the
    estimate is what the pads' MuJoCo poses say, to the engines' agreement."""
    scenario = load_scenario("lift")()
    rows: list[tuple[float, ...]] = []
    truth: list[State] = []
    record = scenario.record

    def compare(t, state, world, controller):  # noqa: ANN001, ANN202
        if not truth:
            truth.append(State(state.robot))
        exact = truth[0]
        exact.grasp = state.grasp  # the same contacts, fixed at the same grasp
        exact.update(*world.true_state(), t)
        T_hat, T_true = state.T_world_object, exact.T_world_object
        R_o = T_true.rotation
        e_p = np.linalg.norm(T_hat.translation - T_true.translation)
        e_R = np.linalg.norm(pin.log3(T_true.rotation.T @ T_hat.rotation))
        e_v = np.linalg.norm(state.v_object[:3] - exact.v_object[:3])
        e_w = np.linalg.norm(state.v_object[3:] - exact.v_object[3:])
        # slip of each pad on the box: pose drift and relative twist since the grasp,
        # moved to the object origin (lever |p_oc|), averaged over the pads
        slip_p = slip_R = slip_v = slip_w = 0.0
        for k, c in enumerate(exact.grasp):
            lever = np.linalg.norm(R_o @ c.T_object_contact.translation)
            rows_k = slice(6 * k, 6 * k + 6)
            xi, nu = exact.contact_error[rows_k], exact.contact_velocity[rows_k]
            slip_p += (np.linalg.norm(xi[:3]) + lever * np.linalg.norm(xi[3:])) / 2
            slip_R += np.linalg.norm(xi[3:]) / 2
            slip_v += (np.linalg.norm(nu[:3]) + lever * np.linalg.norm(nu[3:])) / 2
            slip_w += np.linalg.norm(nu[3:]) / 2
        rows.append((e_p, e_R, e_v, e_w, slip_p, slip_R, slip_v, slip_w))
        return record(t, state, world, controller)

    scenario.record = compare  # type: ignore[method-assign]
    result = scenario.run(duration=3.0)
    assert result.ok, [m for m in result.metrics if not m.ok]
    e_p, e_R, e_v, e_w, slip_p, slip_R, slip_v, slip_w = np.array(rows).T
    # what was measured (µm, mrad, mm/s, mrad/s): printed with -s
    print(
        f"\nestimate - MuJoCo: position {1e6 * e_p.max():.3g} µm, rotation "
        f"{1e3 * e_R.max():.3g} mrad, velocity {1e3 * e_v.max():.3g} mm/s, angular "
        f"{1e3 * e_w.max():.3g} mrad/s; slip {1e6 * slip_p.max():.3g} µm, "
        f"{1e3 * slip_R.max():.3g} mrad"
    )
    tol = 1e-9  # the MuJoCo/Pinocchio kinematics agreement on this model [m, rad]
    # first order in the slip (the drifts are below 1e-3): 1 % for the second order
    assert np.all(e_p <= 1.01 * slip_p + tol)
    assert np.all(e_R <= 1.01 * slip_R + tol)
    assert np.all(e_v <= 1.01 * slip_v + 1e-6)
    assert np.all(e_w <= 1.01 * slip_w + 1e-6)
    assert e_p.max() > 1e-7  # the pads do slip: the bounds are not idle
    assert e_p.max() < 1e-3 and e_R.max() < 1e-2  # under a millimetre, ten milliradians


def test_object_state_true_drives_the_controller_with_mujoco_s_box(
    new_grasp_scene,  # noqa: ANN001
) -> None:
    scene = new_grasp_scene()
    world, state = scene.world, scene.state
    truth = TrueObject(world)
    q, v = truth.estimate(world.read(), state.grasp)
    q_true, v_true = world.true_state()
    assert np.array_equal(q, q_true) and np.array_equal(v, v_true)
    assert isinstance(make_object_state("true", world), TrueObject)
