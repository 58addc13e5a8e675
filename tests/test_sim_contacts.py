"""The simulated pad–box contact (wbc.sim_contacts): explicit pairs whose
friction sticks, checked on the pairs MuJoCo compiles and in a held lift."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wbc import assets
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.scenario import load_scenario
from wbc.sim_contacts import FRICTION_TIMECONST, add_pad_object_pairs, scale_object_friction
from wbc.world import MujocoWorld

PADS = ("left_pad", "right_pad")


def _pad_box_contacts(robot: RobotModel) -> int:
    """MuJoCo's pad–box contacts at the grasp keyframe (pads pressed in)."""
    world = MujocoWorld(robot)
    world.reset_keyframe("grasp")
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    box = m.body("box").id
    return sum(
        (m.geom_bodyid[c.geom1] == box) != (m.geom_bodyid[c.geom2] == box) for c in d.contact
    )


def test_each_pad_gets_a_pair_with_the_box_parameters_and_a_short_friction_time():
    m = RobotModel.from_mjcf(assets.path("dual_panda.xml")).mj_model
    assert m.npair == 2
    box = m.geom("box").id
    for k, pad in enumerate(PADS):
        assert {m.pair_geom1[k], m.pair_geom2[k]} == {box, m.geom(pad).id}
        slide, spin, roll = m.geom_friction[box]
        assert np.array_equal(m.pair_friction[k], [slide, slide, spin, roll, roll])
        assert m.pair_dim[k] == m.geom_condim[box]
        assert np.array_equal(m.pair_solref[k], m.geom_solref[box])
        assert np.array_equal(m.pair_solimp[k], m.geom_solimp[box])
        assert np.array_equal(m.pair_solreffriction[k], [FRICTION_TIMECONST, 1.0])


def test_a_pair_replaces_mujocos_own_contact_it_does_not_add_one():
    with_pairs = RobotModel.from_mjcf(assets.path("dual_panda.xml"))
    without = RobotModel.from_mjcf(assets.path("dual_panda.xml"), friction_timeconst=None)
    assert without.mj_model.npair == 0
    n = _pad_box_contacts(without)
    assert n >= 2  # both pads touch the box at the keyframe
    assert _pad_box_contacts(with_pairs) == n


def test_pairs_follow_the_edited_box_and_keep_a_pair_already_there():
    def edit(spec: mujoco.MjSpec) -> None:
        spec.geom("box").friction = [0.5, 0.01, 0.0001]
        spec.add_pair(geomname1="box", geomname2="left_pad", solreffriction=[0.01, 1.0])

    m = RobotModel.from_mjcf(assets.path("dual_panda.xml"), edit=edit).mj_model
    assert m.npair == 2
    left, right = (
        int(np.flatnonzero((m.pair_geom1 == g) | (m.pair_geom2 == g))[0])
        for g in (m.geom(p).id for p in PADS)
    )
    assert m.pair_solreffriction[left, 0] == 0.01  # the user's pair, as written
    assert np.array_equal(m.pair_friction[right], [0.5, 0.5, 0.01, 0.0001, 0.0001])


def test_geoms_kept_apart_get_no_pair():
    def edit(spec: mujoco.MjSpec) -> None:
        spec.add_exclude(bodyname1="box", bodyname2="left_pad_body")
        spec.geom("right_pad").conaffinity = 0
        spec.geom("right_pad").contype = 0

    m = RobotModel.from_mjcf(assets.path("dual_panda.xml"), edit=edit).mj_model
    assert m.npair == 0


def test_same_priority_and_different_parameters_are_refused():
    spec = mujoco.MjSpec.from_file(str(assets.path("dual_panda.xml")))
    spec.geom("box").priority = 0
    add_pad_object_pairs(spec, PADS, "box")  # the same parameters: no mixing to do
    spec = mujoco.MjSpec.from_file(str(assets.path("dual_panda.xml")))
    spec.geom("box").priority = 0
    spec.geom("box").friction = [0.5, 0.02, 0.0001]
    with pytest.raises(ConfigurationError, match="'box' and 'left_pad' have the same priority 0"):
        add_pad_object_pairs(spec, PADS, "box")


@pytest.mark.parametrize("tau", [0.0, -0.002, float("nan")])
def test_a_bad_friction_time_constant_is_refused(tau):
    spec = mujoco.MjSpec.from_file(str(assets.path("dual_panda.xml")))
    with pytest.raises(ConfigurationError, match="friction_timeconst = .* must be positive"):
        add_pad_object_pairs(spec, PADS, "box", tau)


def test_missing_geoms_and_bodies_are_named():
    spec = mujoco.MjSpec.from_file(str(assets.path("dual_panda.xml")))
    with pytest.raises(ConfigurationError, match="pad geom 'middle_pad' not found"):
        add_pad_object_pairs(spec, ["middle_pad"], "box")
    with pytest.raises(ConfigurationError, match="object body 'ball' not found"):
        add_pad_object_pairs(spec, PADS, "ball")


def test_scaling_the_box_friction_scales_its_pairs():
    m = RobotModel.from_mjcf(assets.path("dual_panda.xml")).mj_model
    box = m.geom("box").id
    before, pairs = m.geom_friction[box].copy(), m.pair_friction.copy()
    scale_object_friction(m, box, 0.5)
    assert m.geom_friction[box, 0] == 0.5 * before[0]
    assert np.array_equal(m.pair_friction[:, :2], 0.5 * pairs[:, :2])
    assert np.array_equal(m.pair_friction[:, 2:], pairs[:, 2:])


def _lift(**overrides) -> dict[str, float]:
    result = load_scenario("lift")(**overrides).run()
    return {m.name: m.value for m in result.metrics}


def test_held_box_sticks_and_tracks_its_target_to_0_2_mm():
    """Estimated object state (the pads' kinematics): the pads hardly walk on
    the box (MuJoCo), so the box follows its target; with MuJoCo's friction as
    soft as the normal contact (5 ms) the pads walk several times farther and
    the box leaves the 0.2 mm bound."""
    sticking = _lift()
    assert sticking["tracking_error_max"] <= 0.2  # [mm]
    assert sticking["slip_max"] <= 0.1  # [mm]
    soft = _lift(sim_friction_timeconst=0.005)
    assert soft["slip_max"] > 2 * sticking["slip_max"]
    assert soft["tracking_error_max"] > 0.2
