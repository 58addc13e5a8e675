"""Tests of wbc.model and wbc.conversions: Pinocchio against MuJoCo on the same MJCF.

MuJoCo's free joint velocity is (world linear velocity of the body origin,
body-frame angular velocity); Pinocchio's free-flyer velocity is (linear,
angular), both in the body frame. With ``v_mj = T(q) v_pin``:

* ``M_pin = Tᵀ M_mj T``;
* ``h_pin = Tᵀ (h_mj + M_mj Ṫ v)``: substitute ``v̇_mj = T v̇ + Ṫ v`` into
  ``M_mj v̇_mj + h_mj = f_mj`` and premultiply by ``Tᵀ``. Only the object's
  linear block of ``T`` (``R``) moves: ``d/dt (R v_lin) − R v̇_lin = Ṙ v_lin =
  R (ω × v_lin)`` with ``ω`` and ``v_lin`` the body-frame (Pinocchio) velocities.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from _grasp import ASSET
from wbc.conversions import quat_wxyz_to_xyzw, quat_xyzw_to_wxyz
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel

N_STATES = 12
ATOL = 1e-8


def random_mujoco_state(robot: RobotModel, rng: np.random.Generator) -> mujoco.MjData:
    """Joints uniform in their limits, object anywhere with a uniform random orientation."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            d.qpos[a : a + 3] = rng.uniform([0.0, -0.5, 0.0], [1.0, 0.5, 1.0])
            quat = rng.normal(size=4)  # uniform on S³ once normalised, either sign of w
            d.qpos[a + 3 : a + 7] = quat / np.linalg.norm(quat)
        else:
            assert m.jnt_limited[j]
            d.qpos[a] = rng.uniform(*m.jnt_range[j])
    d.qvel[:] = rng.normal(scale=1.5, size=m.nv)
    mujoco.mj_forward(m, d)
    return d


def states(robot: RobotModel, n: int = N_STATES, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        d = random_mujoco_state(robot, rng)
        cm = robot.coordinates
        yield d, cm.q_from_mujoco(d.qpos), cm.v_from_mujoco(d.qpos, d.qvel)


def full_mass_matrix(robot: RobotModel, d: mujoco.MjData) -> np.ndarray:
    nv = robot.mj_model.nv
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(robot.mj_model, d, M)
    return M


def symmetric(M: np.ndarray) -> np.ndarray:
    return np.triu(M) + np.triu(M, 1).T


def test_model_sizes_and_object(robot: RobotModel) -> None:
    m = robot.mj_model
    assert robot.model.nv == m.nv == 20
    assert robot.model.nq == m.nq == 21
    assert robot.na == m.nu == 14
    assert robot.object_mass == pytest.approx(1.0)
    # the object free-flyer carries the MJCF box inertia: m/3 (b² + c²) about its centre
    inertia = robot.model.inertias[robot.model.getJointId("box")]
    h = np.array([0.075, 0.1, 0.075])
    expected = np.array([h[1] ** 2 + h[2] ** 2, h[0] ** 2 + h[2] ** 2, h[0] ** 2 + h[1] ** 2]) / 3
    np.testing.assert_allclose(inertia.inertia, np.diag(expected), atol=1e-12)
    np.testing.assert_allclose(inertia.lever, 0.0, atol=1e-12)
    np.testing.assert_array_equal(
        robot.torque_limit, [87.0] * 4 + [12.0] * 3 + [87.0] * 4 + [12.0] * 3
    )
    assert {p.name for p in robot.pads} == {"left", "right"}
    for pad in robot.pads:
        assert (pad.half_length, pad.half_width) == (0.05, 0.05)


def test_mass_matrix_matches_mujoco(robot: RobotModel) -> None:
    data = robot.model.createData()
    for d, q, _ in states(robot):
        T = robot.coordinates.velocity_map(q, robot.mj_model.nv)
        M_pin = symmetric(pin.crba(robot.model, data, q))
        np.testing.assert_allclose(M_pin, T.T @ full_mass_matrix(robot, d) @ T, rtol=0, atol=ATOL)


def test_bias_forces_match_mujoco(robot: RobotModel) -> None:
    cm = robot.coordinates
    data = robot.model.createData()
    i, a = cm.object_v_pin, cm.object_dof_mj
    for d, q, v in states(robot):
        h_pin = pin.nonLinearEffects(robot.model, data, q, v)
        # robot joints: same coordinates in both engines
        np.testing.assert_allclose(
            h_pin[cm.joint_v_pin], d.qfrc_bias[cm.joint_dof_mj], rtol=0, atol=ATOL
        )
        # object: T depends on q; add M_mj Ṫ v with Ṫ v = R (ω × v_lin) on the linear block
        T = cm.velocity_map(q, robot.mj_model.nv)
        Tdot_v = np.zeros(robot.mj_model.nv)
        Tdot_v[a : a + 3] = cm.object_rotation(q) @ np.cross(v[i + 3 : i + 6], v[i : i + 3])
        h_mj = T.T @ (d.qfrc_bias + full_mass_matrix(robot, d) @ Tdot_v)
        np.testing.assert_allclose(h_pin, h_mj, rtol=0, atol=ATOL)
        # the Ṫ v term matters (it is what a naive Tᵀ h_mj misses)
        assert np.abs(T.T @ d.qfrc_bias - h_pin)[i : i + 3].max() > 1e-3


def test_ddt_of_velocity_map_is_rotation_times_cross(robot: RobotModel) -> None:
    """``d/dt T(q(t)) v = R (ω × v_lin)`` on the object's linear block, by finite differences."""
    cm = robot.coordinates
    nv_mj = robot.mj_model.nv
    i, a = cm.object_v_pin, cm.object_dof_mj
    eps = 1e-6
    for _, q, v in states(robot, n=3, seed=1):
        T_plus = cm.velocity_map(pin.integrate(robot.model, q, eps * v), nv_mj)
        T_minus = cm.velocity_map(pin.integrate(robot.model, q, -eps * v), nv_mj)
        fd = (T_plus - T_minus) @ v / (2 * eps)
        expected = np.zeros(nv_mj)
        expected[a : a + 3] = cm.object_rotation(q) @ np.cross(v[i + 3 : i + 6], v[i : i + 3])
        np.testing.assert_allclose(fd, expected, rtol=0, atol=1e-8)


def test_pad_site_poses_match_mujoco(robot: RobotModel) -> None:
    data = robot.model.createData()
    for d, q, _ in states(robot):
        pin.framesForwardKinematics(robot.model, data, q)
        for pad in robot.pads:
            sid = robot.mj_model.site(pad.site).id
            oMf = data.oMf[pad.frame_id]
            np.testing.assert_allclose(oMf.translation, d.site_xpos[sid], rtol=0, atol=ATOL)
            np.testing.assert_allclose(
                oMf.rotation, d.site_xmat[sid].reshape(3, 3), rtol=0, atol=ATOL
            )
        # the object frame (quaternion order xyzw vs wxyz)
        bid = robot.mj_model.body(robot.object_body).id
        oMo = data.oMf[robot.object_frame_id]
        np.testing.assert_allclose(oMo.translation, d.xpos[bid], rtol=0, atol=ATOL)
        np.testing.assert_allclose(oMo.rotation, d.xmat[bid].reshape(3, 3), rtol=0, atol=ATOL)


def test_pad_and_object_jacobians_match_mujoco(robot: RobotModel) -> None:
    m = robot.mj_model
    nv = m.nv
    data = robot.model.createData()
    jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
    for d, q, v in states(robot):
        T = robot.coordinates.velocity_map(q, nv)
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        for pad in robot.pads:
            mujoco.mj_jacSite(m, d, jacp, jacr, m.site(pad.site).id)
            J_pin = pin.getFrameJacobian(robot.model, data, pad.frame_id, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(J_pin, np.vstack([jacp, jacr]) @ T, rtol=0, atol=ATOL)
            # and the twist of the site itself
            np.testing.assert_allclose(
                J_pin @ v, np.vstack([jacp, jacr]) @ d.qvel, rtol=0, atol=ATOL
            )
        # the object: here T's rotation block is exercised
        mujoco.mj_jacBody(m, d, jacp, jacr, m.body(robot.object_body).id)
        J_pin = pin.getFrameJacobian(
            robot.model, data, robot.object_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(J_pin, np.vstack([jacp, jacr]) @ T, rtol=0, atol=ATOL)


def test_conversion_round_trips(robot: RobotModel) -> None:
    cm = robot.coordinates
    m = robot.mj_model
    a = cm.object_qpos_mj
    for d, q, v in states(robot):
        qpos, qvel = np.full(m.nq, np.nan), np.full(m.nv, np.nan)
        cm.qpos_from_pinocchio(q, qpos)
        cm.qvel_from_pinocchio(q, v, qvel)
        np.testing.assert_allclose(qpos, d.qpos, rtol=0, atol=1e-15)  # every entry written
        np.testing.assert_allclose(qvel, d.qvel, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cm.velocity_map(q, m.nv) @ v, d.qvel, rtol=0, atol=1e-12)
        # quaternion order: MuJoCo (w, x, y, z), Pinocchio (x, y, z, w)
        i = cm.object_q_pin
        np.testing.assert_array_equal(q[i + 3 : i + 7], d.qpos[[a + 4, a + 5, a + 6, a + 3]])
        np.testing.assert_array_equal(
            quat_xyzw_to_wxyz(quat_wxyz_to_xyzw(d.qpos[a + 3 : a + 7])), d.qpos[a + 3 : a + 7]
        )


def test_free_joint_velocity_frames(robot: RobotModel) -> None:
    """Pinocchio's object twist, LOCAL and world-aligned, equals MuJoCo's at the body origin."""
    m = robot.mj_model
    bid = m.body(robot.object_body).id
    data = robot.model.createData()
    res = np.zeros(6)  # MuJoCo order: (angular, linear)
    for d, q, v in states(robot):
        pin.forwardKinematics(robot.model, data, q, v)
        pin.updateFramePlacements(robot.model, data)
        fid = robot.object_frame_id
        for flg_local, ref in ((0, pin.LOCAL_WORLD_ALIGNED), (1, pin.LOCAL)):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, res, flg_local)
            twist = pin.getFrameVelocity(robot.model, data, fid, ref)
            np.testing.assert_allclose(twist.linear, res[3:], rtol=0, atol=ATOL)
            np.testing.assert_allclose(twist.angular, res[:3], rtol=0, atol=ATOL)
        # MuJoCo's qvel holds the world linear velocity and the body angular velocity
        a = robot.coordinates.object_dof_mj
        R = d.xmat[bid].reshape(3, 3)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, res, 0)
        np.testing.assert_allclose(d.qvel[a : a + 3], res[3:], rtol=0, atol=ATOL)
        np.testing.assert_allclose(R @ d.qvel[a + 3 : a + 6], res[:3], rtol=0, atol=ATOL)


def test_kinetic_energy_matches_mujoco(robot: RobotModel) -> None:
    data = robot.model.createData()
    for d, q, v in states(robot):
        M_pin = symmetric(pin.crba(robot.model, data, q))
        ke_pin = 0.5 * v @ M_pin @ v
        ke_mj = 0.5 * d.qvel @ full_mass_matrix(robot, d) @ d.qvel
        mujoco.mj_energyVel(robot.mj_model, d)
        assert ke_pin > 0.1
        assert ke_pin == pytest.approx(ke_mj, rel=1e-12)
        assert ke_pin == pytest.approx(d.energy[1], rel=1e-12)
        assert ke_pin == pytest.approx(pin.computeKineticEnergy(robot.model, data, q, v), rel=1e-12)


def test_neutral_puts_object_at_its_mjcf_pose(robot: RobotModel) -> None:
    q = robot.neutral()
    i = robot.coordinates.object_q_pin
    np.testing.assert_allclose(q[i : i + 3], [0.5, 0.0, 0.325])
    np.testing.assert_allclose(q[i + 3 : i + 7], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(q[robot.coordinates.joint_q_pin], 0.0)


# ---------------------------------------------------------------- errors


def test_missing_mjcf_file(tmp_path) -> None:
    path = tmp_path / "no_such_robot.xml"
    with pytest.raises(ConfigurationError, match="MJCF file not found.*no_such_robot.xml"):
        RobotModel.from_mjcf(path)


def test_unknown_object_body() -> None:
    with pytest.raises(ConfigurationError, match="object body 'crate' not found"):
        RobotModel.from_mjcf(ASSET, object_body="crate")


def test_object_body_without_free_joint() -> None:
    with pytest.raises(ConfigurationError, match="object body 'table' must be .* free joint"):
        RobotModel.from_mjcf(ASSET, object_body="table")


def test_unknown_pad_name(robot: RobotModel) -> None:
    with pytest.raises(ConfigurationError, match="pad 'middle'.*'middle_pad_site'"):
        RobotModel.from_mjcf(ASSET, pads=("left", "middle"))
    with pytest.raises(
        ConfigurationError, match=r"unknown pad 'middle'; pads are \['left', 'right'\]"
    ):
        robot.pad("middle")
    assert robot.pad("right").site == "right_pad_site"


def test_compiled_state_conversion_matches_the_reference(robot: RobotModel) -> None:
    """``CoordinateMap.state_from_mujoco`` equals ``q_from_mujoco`` and ``v_from_mujoco``."""
    cm = robot.coordinates
    for d, _, _ in states(robot):
        d.qpos[robot.coordinates.object_qpos_mj + 3 :][:4] *= 1.3  # not normalised
        q_ref, v_ref = cm.q_from_mujoco(d.qpos), cm.v_from_mujoco(d.qpos, d.qvel)
        q_fast, v_fast = cm.state_from_mujoco(d.qpos, d.qvel)
        np.testing.assert_array_equal(q_fast, q_ref)
        np.testing.assert_allclose(v_fast, v_ref, rtol=0, atol=1e-14)
