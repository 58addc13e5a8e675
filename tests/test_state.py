"""Tests of wbc.state: input checks, closed-chain inertia, contact Jacobians and drifts.

Frames: the contact frame ``C`` is fixed to the object at the grasp and
coincides then with the pad site frame; ``J_c v`` is the twist of ``C``
relative to the pad, in ``C``; ``J̇_c v`` is ``d/dt (J_c v)`` at ``q̈ = 0``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import _grasp
from wbc.exceptions import StateError
from wbc.model import RobotModel
from wbc.state import State

DT_FD = 1e-6  # finite-difference step along v [s]


def grasped_state(grasp_state: State, dq: np.ndarray, v: np.ndarray) -> State:
    """A fresh State grasped at the scenario's grasp, then moved to ``q0 ⊕ dq`` with ``v``."""
    robot = grasp_state.robot
    state = State(robot)
    state.update(grasp_state.q, np.zeros(robot.nv))
    state.set_grasp()
    state.update(pin.integrate(robot.model, grasp_state.q, dq), v)
    return state


def relative_pose_log(state: State) -> list[np.ndarray]:
    """``log6(T_pad⁻¹ T_C)`` of each contact, recomputed from the poses."""
    out = []
    for contact, terms in zip(state.grasp, state.contacts, strict=True):
        T_pad = state.T_world_pad[state.robot.pads.index(contact.pad)]
        out.append(pin.log6(T_pad.actInv(terms.T_world_contact)).vector)
    return out


# ---------------------------------------------------------------- input checks


@pytest.mark.parametrize(
    ("q_size", "v_size", "message"),
    [
        (20, 20, r"q has shape \(20,\), expected \(21,\)"),
        (22, 20, r"q has shape \(22,\), expected \(21,\)"),
        (21, 21, r"v has shape \(21,\), expected \(20,\)"),
        (21, 0, r"v has shape \(0,\), expected \(20,\)"),
    ],
)
def test_update_rejects_wrong_shapes(
    grasp_state: State, q_size: int, v_size: int, message: str
) -> None:
    state = State(grasp_state.robot)
    q = np.resize(grasp_state.q, q_size)
    with pytest.raises(StateError, match=message):
        state.update(q, np.zeros(v_size))


def test_update_rejects_matrix_shaped_input(grasp_state: State) -> None:
    state = State(grasp_state.robot)
    with pytest.raises(StateError, match=r"q has shape \(1, 21\)"):
        state.update(grasp_state.q[None, :], np.zeros(20))


@pytest.mark.parametrize(
    ("which", "index", "value"),
    [("q", 3, np.nan), ("q", 17, np.inf), ("v", 0, np.nan), ("v", 19, -np.inf)],
)
def test_update_rejects_non_finite(
    grasp_state: State, which: str, index: int, value: float
) -> None:
    state = State(grasp_state.robot)
    state.update(grasp_state.q, np.zeros(20))
    q_before = state.q.copy()
    q, v = grasp_state.q.copy(), np.zeros(20)
    (q if which == "q" else v)[index] = value
    with pytest.raises(StateError, match=f"^{which} contains NaN or inf"):
        state.update(q, v)
    np.testing.assert_array_equal(state.q, q_before)  # a rejected update changes nothing


def test_state_vectors_are_read_only(grasp_state: State) -> None:
    with pytest.raises(ValueError, match="read-only"):
        grasp_state.q[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        grasp_state.v[0] = 1.0


def test_update_poses_gives_the_poses_of_update(grasp_state: State) -> None:
    """The poses of update_poses are those of a full update at the same (q, v), to
    round-off; the dynamic terms stay the last update's."""
    robot = grasp_state.robot
    rng = np.random.default_rng(5)
    q = pin.integrate(robot.model, grasp_state.q, 0.2 * rng.standard_normal(robot.nv))
    v = rng.standard_normal(robot.nv)
    full, poses = State(robot), State(robot)
    full.update(q, v, 0.5)
    poses.update(grasp_state.q, np.zeros(robot.nv))
    M_before = poses.M.copy()
    poses.update_poses(q, v, 0.5)
    assert poses.poses_only and not full.poses_only
    assert poses.t == 0.5 and np.array_equal(poses.q, q) and np.array_equal(poses.v, v)
    np.testing.assert_allclose(
        poses.T_world_object_homogeneous, full.T_world_object_homogeneous, rtol=0, atol=1e-12
    )
    for mine, theirs in zip(poses.T_world_pad, full.T_world_pad, strict=True):
        np.testing.assert_allclose(mine.homogeneous, theirs.homogeneous, rtol=0, atol=1e-12)
    assert not np.allclose(poses.T_world_object_homogeneous, grasp_state.T_world_object_homogeneous)
    np.testing.assert_array_equal(poses.M, M_before)  # not this tick's: documented
    with pytest.raises(StateError, match=r"q has shape \(20,\)"):
        poses.update_poses(q[:-1], v)
    poses.update(q, v, 0.5)
    assert not poses.poses_only


# ---------------------------------------------------------------- object inertia


def closed_chain_response(state: State) -> np.ndarray:
    """``J_o q̈`` for each unit object wrench, from the KKT system of the grasped dynamics.

    ``M q̈ = J_oᵀ w + J_cᵀ λ``, ``J_c q̈ = 0`` (no velocity, no gravity: the
    linear response), column ``i`` for ``w = e_i``; this is ``J_o P J_oᵀ``.
    """
    M, Jc, Jo = state.M, state.J_contacts, state.J_object
    nv, k = M.shape[0], Jc.shape[0]
    kkt = np.block([[M, -Jc.T], [Jc, np.zeros((k, k))]])
    rhs = np.vstack([Jo.T, np.zeros((k, 6))])
    qdd = np.linalg.solve(kkt, rhs)[:nv]
    return Jo @ qdd


def object_own_inertia(state: State) -> np.ndarray:
    """Spatial inertia of the box alone about its centre, world-aligned.

    The MJCF box: 0.15 × 0.2 × 0.15 m, 1 kg.
    """
    h = np.array([0.075, 0.1, 0.075])
    I_body = np.diag([h[1] ** 2 + h[2] ** 2, h[0] ** 2 + h[2] ** 2, h[0] ** 2 + h[1] ** 2]) / 3
    R = state.T_world_object.rotation
    out = np.zeros((6, 6))
    out[:3, :3] = np.eye(3)
    out[3:, 3:] = R @ I_body @ R.T
    return out


@pytest.mark.parametrize("perturbed", [False, True])
def test_object_inertia_is_the_closed_chain_inertia(grasp_state: State, perturbed: bool) -> None:
    rng = np.random.default_rng(3)
    dq = 0.05 * rng.normal(size=20) if perturbed else np.zeros(20)
    state = grasped_state(grasp_state, dq, rng.normal(size=20))
    Lambda = state.object_inertia
    np.testing.assert_array_equal(Lambda, Lambda.T)
    assert np.linalg.eigvalsh(Lambda)[0] > 0.0
    np.testing.assert_allclose(
        Lambda, np.linalg.inv(closed_chain_response(state)), rtol=1e-9, atol=1e-9
    )
    # the arms add inertia: Λ_c ⪰ the box's own inertia, strictly in every direction
    assert np.linalg.eigvalsh(Lambda - object_own_inertia(state))[0] > 1e-3


def test_released_object_inertia_is_the_box(grasp_state: State) -> None:
    state = grasped_state(grasp_state, np.zeros(20), np.zeros(20))
    state.set_grasp([])
    assert state.contacts == [] and state.J_contacts.shape == (0, 20)
    np.testing.assert_allclose(state.object_inertia, object_own_inertia(state), atol=1e-12)


def test_terms_are_overwritten_in_place_and_resized_with_the_grasp(grasp_state: State) -> None:
    """Like Pinocchio's ``Data``: the next update writes the same arrays (no
    allocation per tick); a grasp of another size gets arrays of its size."""
    rng = np.random.default_rng(12)
    state = grasped_state(grasp_state, np.zeros(20), np.zeros(20))
    M, J_c, drift, q = state.M, state.J_contacts, state.contact_drift, state.q
    M_before = M.copy()
    state.update(
        pin.integrate(state.model, state.q, 0.1 * rng.normal(size=20)), rng.normal(size=20)
    )
    assert state.M is M and np.shares_memory(state.J_contacts, J_c)
    assert state.contact_drift is drift and np.abs(drift).max() > 0.0
    assert not np.allclose(M, M_before)  # the new tick's values
    assert state.q is not q  # q and v are each tick's copies
    state.set_grasp(["left"])
    assert state.J_contacts.shape == (6, 20) and state.contact_drift.shape == (6,)
    assert state.J_object.shape == (6, 20)


# ---------------------------------------------------------------- rigid-body terms


@pytest.mark.parametrize(
    ("pads", "object_body"), [(("left", "right"), "box"), (("right",), "box"), ((), None)]
)
def test_terms_match_pinocchio(pads: tuple[str, ...], object_body: str | None) -> None:
    """Pad poses, LOCAL Jacobians, twists and drifts, ``M``, ``h``, ``g`` and the
    object pose, read off views of Pinocchio's data, equal Pinocchio's own calls."""
    robot = RobotModel.from_mjcf(_grasp.ASSET, pads=pads, object_body=object_body)
    model = robot.model
    state, reference = State(robot), model.createData()
    rng = np.random.default_rng(11)
    for _ in range(3):  # successive updates: the views follow Pinocchio's data
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v = rng.normal(size=model.nv)
        state.update(q, v)
        pin.computeAllTerms(model, reference, q, v)
        pin.updateFramePlacements(model, reference)
        M = np.triu(reference.M) + np.triu(reference.M, 1).T
        np.testing.assert_allclose(state.M, M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state.h, reference.nle, rtol=0, atol=1e-12)
        np.testing.assert_allclose(state.g, reference.g, rtol=0, atol=1e-12)
        assert len(state.J_pad) == len(pads)
        for k, pad in enumerate(robot.pads):
            f = pad.frame_id
            J = pin.getFrameJacobian(model, reference, f, pin.LOCAL)
            a = pin.getFrameAcceleration(model, reference, f, pin.LOCAL).vector
            assert np.abs(J).max() > 0.1 and np.abs(a).max() > 0.1
            T = reference.oMf[f].homogeneous
            np.testing.assert_allclose(state.T_world_pad[k].homogeneous, T, atol=1e-12)
            np.testing.assert_allclose(state.J_pad[k], J, rtol=0, atol=1e-12)
            np.testing.assert_allclose(state.v_pad[k], J @ v, rtol=0, atol=1e-12)
            np.testing.assert_allclose(state.a_pad_drift[k], a, rtol=0, atol=1e-10)
        if object_body is None:
            assert state.T_world_object is None
        else:
            T = reference.oMf[robot.object_frame_id].homogeneous
            np.testing.assert_allclose(state.T_world_object.homogeneous, T, atol=1e-12)
            np.testing.assert_allclose(state.T_world_object_homogeneous, T, atol=1e-12)


# ---------------------------------------------------------------- object terms


def test_object_jacobian_and_drift(grasp_state: State) -> None:
    rng = np.random.default_rng(4)
    v = rng.normal(size=20)
    state = grasped_state(grasp_state, 0.05 * rng.normal(size=20), v)
    model, model_data = state.model, state.model.createData()
    pin.computeJointJacobians(model, model_data, state.q)
    pin.updateFramePlacements(model, model_data)
    J = pin.getFrameJacobian(
        model, model_data, state.robot.object_frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    np.testing.assert_allclose(state.J_object, J, atol=1e-12)
    np.testing.assert_allclose(state.v_object, J @ v, atol=1e-12)
    # J̇_o v = d/dt (J_o v) along q ⊕ t v (q̈ = 0)
    plus = grasped_state(grasp_state, np.zeros(20), v)
    plus.update(pin.integrate(model, state.q, DT_FD * v), v)
    minus = grasped_state(grasp_state, np.zeros(20), v)
    minus.update(pin.integrate(model, state.q, -DT_FD * v), v)
    fd = (plus.v_object - minus.v_object) / (2 * DT_FD)
    np.testing.assert_allclose(state.a_object_drift, fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    assert np.abs(fd).max() > 0.1


def test_grasp_map_matches_contact_jacobian(grasp_state: State) -> None:
    """The object's generalized force of the contact wrenches, ``J_c,oᵀ λ``, is ``J_oᵀ G λ``."""
    rng = np.random.default_rng(5)
    state = grasped_state(grasp_state, 0.05 * rng.normal(size=20), np.zeros(20))
    i = state.robot.coordinates.object_v_pin
    obj = slice(i, i + 6)
    for _ in range(5):
        lam = rng.normal(size=12)
        np.testing.assert_allclose(
            state.J_contacts[:, obj].T @ lam, state.J_object[:, obj].T @ state.G @ lam, atol=1e-12
        )
        for k in range(2):
            np.testing.assert_allclose(
                state.contact_wrench_to_object(k) @ lam[6 * k : 6 * k + 6],
                state.G[:, 6 * k : 6 * k + 6] @ lam[6 * k : 6 * k + 6],
                atol=1e-12,
            )


# ---------------------------------------------------------------- contacts


def test_contact_error_is_zero_at_the_grasp(grasp_state: State) -> None:
    assert len(grasp_state.contacts) == 2
    for terms in grasp_state.contacts:
        np.testing.assert_allclose(terms.error, 0.0, atol=1e-12)
        np.testing.assert_allclose(terms.velocity, 0.0, atol=0.0)
        np.testing.assert_allclose(terms.drift, 0.0, atol=0.0)


@pytest.mark.parametrize("perturbed", [False, True])
def test_contact_jacobian_is_the_relative_pose_rate(grasp_state: State, perturbed: bool) -> None:
    """``d/dt log6(T_pad⁻¹ T_C) = Jlog6 · J_c v`` (Jlog6 = I at the grasp) along a random v."""
    rng = np.random.default_rng(6 + perturbed)
    dq = 0.05 * rng.normal(size=20) if perturbed else np.zeros(20)
    v = rng.normal(size=20)
    state = grasped_state(grasp_state, dq, v)
    model = state.model
    errors = relative_pose_log(state)
    if perturbed:
        assert min(np.abs(e).max() for e in errors) > 1e-2  # away from the grasp
    logs = []
    for sign in (1.0, -1.0):
        moved = grasped_state(grasp_state, np.zeros(20), v)
        moved.update(pin.integrate(model, state.q, sign * DT_FD * v), v)
        logs.append(relative_pose_log(moved))
    for k, terms in enumerate(state.contacts):
        np.testing.assert_allclose(terms.error, errors[k], atol=1e-12)
        np.testing.assert_allclose(terms.velocity, terms.J @ v, atol=1e-12)
        rate = (logs[0][k] - logs[1][k]) / (2 * DT_FD)
        expected = pin.Jlog6(pin.exp6(errors[k])) @ (terms.J @ v)
        np.testing.assert_allclose(rate, expected, rtol=0, atol=1e-5 * np.abs(expected).max())


@pytest.mark.parametrize("perturbed", [False, True])
def test_contact_drift_is_the_rate_of_the_relative_twist(
    grasp_state: State, perturbed: bool
) -> None:
    """``J̇_c v = d/dt (J_c(q) v)`` along ``q ⊕ t v`` with ``v`` fixed (``q̈ = 0``)."""
    rng = np.random.default_rng(8 + perturbed)
    dq = 0.05 * rng.normal(size=20) if perturbed else np.zeros(20)
    v = rng.normal(size=20)
    state = grasped_state(grasp_state, dq, v)
    model = state.model
    twists = []
    for sign in (1.0, -1.0):
        moved = grasped_state(grasp_state, np.zeros(20), v)
        moved.update(pin.integrate(model, state.q, sign * DT_FD * v), v)
        twists.append([terms.J @ v for terms in moved.contacts])
    for k, terms in enumerate(state.contacts):
        rate = (twists[0][k] - twists[1][k]) / (2 * DT_FD)
        assert np.abs(rate).max() > 0.1
        np.testing.assert_allclose(terms.drift, rate, rtol=0, atol=1e-5 * np.abs(rate).max())


def test_contact_drift_is_quadratic_in_v(grasp_state: State) -> None:
    rng = np.random.default_rng(10)
    v = rng.normal(size=20)
    state = grasped_state(grasp_state, np.zeros(20), np.zeros(20))
    for terms in state.contacts:
        np.testing.assert_array_equal(terms.drift, 0.0)
    state.update(state.q, v)
    drift = [terms.drift.copy() for terms in state.contacts]
    state.update(state.q, 2 * v)
    for k, terms in enumerate(state.contacts):
        assert np.abs(drift[k]).max() > 0.1
        np.testing.assert_allclose(terms.drift, 4 * drift[k], rtol=1e-12, atol=1e-12)
