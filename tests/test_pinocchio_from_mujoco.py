"""The Pinocchio model read from a compiled MuJoCo model (wbc.pinocchio_from_mujoco).

Judged against MuJoCo itself (mass matrix, bias forces, site poses) on a
scene made to hit every case the reader handles, and against Pinocchio's
own MJCF parser on the scenarios' scene.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from test_model import ATOL, full_mass_matrix, states, symmetric

from _grasp import ASSET
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.pinocchio_from_mujoco import pinocchio_from_mujoco

#: Unaligned and negative hinge axes, a joint anchor off the body origin, a
#: slide joint, a welded body with a site between two joints, a site on a
#: rotated welded body, a second top-level tree; gear 3 and an asymmetric
#: ctrlrange on one motor.
ODD = """
<mujoco>
  <option gravity="0.3 -0.2 -9.7"/>
  <worldbody>
    <body name="a0" pos="0.1 0.2 0.3" quat="0.9 0.1 0.3 0.2">
      <joint name="a1" type="hinge" axis="0.3 -0.5 0.8" pos="0.02 -0.01 0.05" range="-2 2"
             armature="0.05"/>
      <geom type="capsule" size="0.04" fromto="0 0 0 0.3 0 0" mass="1.3"/>
      <body name="a_weld" pos="0.3 0 0" euler="0.4 -0.2 0.9">
        <geom type="box" size="0.03 0.02 0.01" pos="0.01 0.02 0" mass="0.4"/>
        <site name="a_weld_site" pos="0.01 -0.02 0.03" euler="0.1 0.2 0.3"/>
        <body name="a2" pos="0.05 0 0">
          <joint name="a2" type="slide" axis="0 0 -1" range="-0.1 0.2" armature="0.2"/>
          <geom type="sphere" size="0.05" pos="0 0.02 0.03" mass="0.7"/>
          <body name="a3" pos="0 0 0.1">
            <joint name="a3" type="hinge" axis="0 1 0" range="-1 1"/>
            <geom type="box" size="0.05 0.02 0.03" pos="0.04 0 0" euler="0.3 0 0" mass="0.5"/>
            <site name="tip" pos="0.1 0.01 0" quat="0.5 0.5 0.5 0.5"/>
          </body>
        </body>
      </body>
    </body>
    <body name="b0" pos="-0.4 0 0.1">
      <joint name="b1" type="hinge" axis="0 0 -1" range="-3 3"/>
      <geom type="capsule" size="0.03" fromto="0 0 0 0 0.2 0.1" mass="0.9"/>
    </body>
  </worldbody>
  <actuator>
    <motor joint="b1" ctrlrange="-5 5"/>
    <motor joint="a3" ctrlrange="-1 2" gear="3"/>
    <motor joint="a1" ctrlrange="-4 4"/>
    <motor joint="a2" ctrlrange="-9 9"/>
  </actuator>
</mujoco>
"""


@pytest.fixture(scope="module")
def odd() -> RobotModel:
    return RobotModel.from_spec(mujoco.MjSpec.from_string(ODD), pads=(), object_body=None)


def test_odd_scene_dynamics_match_mujoco(odd: RobotModel) -> None:
    data = odd.model.createData()
    np.testing.assert_allclose(odd.model.gravity.linear, [0.3, -0.2, -9.7])
    for d, q, v in states(odd, n=6):
        M = symmetric(pin.crba(odd.model, data, q))
        np.testing.assert_allclose(M, full_mass_matrix(odd, d), rtol=0, atol=ATOL)
        h = pin.nonLinearEffects(odd.model, data, q, v)
        np.testing.assert_allclose(h, d.qfrc_bias, rtol=0, atol=ATOL)


def test_odd_scene_site_poses_match_mujoco(odd: RobotModel) -> None:
    data = odd.model.createData()
    m = odd.mj_model
    for d, q, _ in states(odd, n=6, seed=1):
        pin.framesForwardKinematics(odd.model, data, q)
        for name in ("a_weld_site", "tip"):
            T = data.oMf[odd.model.getFrameId(name)]
            np.testing.assert_allclose(T.translation, d.site_xpos[m.site(name).id], atol=1e-12)
            R = d.site_xmat[m.site(name).id].reshape(3, 3)
            np.testing.assert_allclose(T.rotation, R, atol=1e-12)


def test_odd_scene_limits_gear_and_order(odd: RobotModel) -> None:
    """Limits and armature as MuJoCo has them; motors in their own order, the
    geared one limited to ``3 · min(1, 2)`` N·m."""
    m = odd.mj_model
    model = odd.model
    j = model.joints[model.getJointId("a2")]
    assert (model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]) == (-0.1, 0.2)
    assert model.armature[j.idx_v] == 0.2
    names = [m.joint(m.actuator_trnid[a, 0]).name for a in odd.actuator_ids]
    assert names == ["b1", "a3", "a1", "a2"]
    np.testing.assert_array_equal(odd.torque_limit, [5.0, 3.0, 4.0, 9.0])
    np.testing.assert_array_equal(odd.actuator_gear, [1.0, 3.0, 1.0, 1.0])


def test_matches_pinocchios_mjcf_parser_on_the_scenario_scene(robot: RobotModel) -> None:
    """On ``dual_panda.xml`` the model read from the compiled scene equals
    Pinocchio's parser's (``robot``, from ``from_mjcf``) in ``M``, ``h`` and pad poses."""
    spec = RobotModel.from_spec(mujoco.MjSpec.from_file(str(ASSET)))
    a, b = robot.model.createData(), spec.model.createData()
    for _, q, v in states(robot, n=4):
        np.testing.assert_allclose(
            pin.crba(spec.model, b, q), pin.crba(robot.model, a, q), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            pin.nonLinearEffects(spec.model, b, q, v),
            pin.nonLinearEffects(robot.model, a, q, v),
            rtol=0,
            atol=1e-11,
        )
        pin.framesForwardKinematics(spec.model, b, q)
        pin.framesForwardKinematics(robot.model, a, q)
        for pad in robot.pads:
            np.testing.assert_allclose(
                b.oMf[spec.pad(pad.name).frame_id].homogeneous,
                a.oMf[pad.frame_id].homogeneous,
                atol=1e-12,
            )


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('<body name="x"><joint name="x" type="ball"/><geom size="0.1"/></body>',
         "joint 'x' of body 'x' is not a hinge or slide joint"),
        ('<body name="x"><joint name="x1"/><joint name="x2"/><geom size="0.1"/></body>',
         "body 'x' has 2 joints"),
        ('<body name="x" gravcomp="1"><joint name="x"/><geom size="0.1"/></body>',
         "body 'x' has gravcomp=1.0"),
    ],
)  # fmt: skip
def test_unreadable_bodies_raise(body: str, message: str) -> None:
    m = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{body}</worldbody></mujoco>")
    with pytest.raises(ConfigurationError, match=message):
        pinocchio_from_mujoco(m)
