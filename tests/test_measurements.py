"""The per-cycle measurement path: MuJoCo grasp measurements, cone margins, the log."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest
from conftest import GraspScene

from wbc.exceptions import ConfigurationError
from wbc.log import Log
from wbc.state import State
from wbc.world import MujocoWorld
from wbc.wrench_cone import FZ, ConeMargins, cone_margins, contact_wrench_cone, friction_pyramid


def reference_contact_wrenches(world: MujocoWorld, state: State) -> np.ndarray:
    """Contact by contact with ``pin.SE3``: the plain form of ``contact_wrenches``."""
    model, data = world.model, world.data
    body = model.body(world.robot.object_body).id
    object_geoms = set(np.flatnonzero(model.geom_bodyid == body).tolist())
    T_object = world.object_pose()
    out = np.zeros((len(state.grasp), 6))
    f6 = np.zeros(6)
    for k, contact in enumerate(state.grasp):
        pad_geom = model.geom(contact.pad.geom).id
        T_contact = T_object * contact.T_object_contact
        force, torque = np.zeros(3), np.zeros(3)
        for i in range(data.ncon):
            g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
            if g1 == pad_geom and g2 in object_geoms:
                sign = 1.0
            elif g2 == pad_geom and g1 in object_geoms:
                sign = -1.0
            else:
                continue
            mujoco.mj_contactForce(model, data, i, f6)
            frame = data.contact.frame[i].reshape(3, 3)
            f_world = sign * frame.T @ f6[:3]
            force += f_world
            arm = data.contact.pos[i] - T_contact.translation
            torque += sign * frame.T @ f6[3:] + np.cross(arm, f_world)
        out[k] = np.concatenate([T_contact.rotation.T @ force, T_contact.rotation.T @ torque])
    return out


@pytest.fixture(scope="module")
def held(new_grasp_scene: Callable[[], GraspScene]) -> GraspScene:
    """A scene squeezed for 50 cycles: both pads press on the box."""
    scene = new_grasp_scene()
    scene.run(50)
    return scene


def test_contact_wrenches_match_the_contact_by_contact_sum(held: GraspScene) -> None:
    world, state = held.world, held.state
    measured = world.contact_wrenches(state)
    assert measured.shape == (2, 6)
    assert np.all(measured[:, FZ] > 1.0)  # both pads squeeze
    expected = reference_contact_wrenches(world, state)
    scale = np.abs(expected).max(axis=0)
    np.testing.assert_allclose(measured, expected, rtol=0, atol=1e-12 * scale.max())


def test_contact_wrenches_decode_friction_pyramids(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """With pyramidal cones MuJoCo's ``efc_force`` rows are pyramid edges, not forces."""
    scene = new_grasp_scene()
    scene.world.model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    scene.run(30)
    world, state = scene.world, scene.state
    assert world.data.ncon and np.all(world.data.contact.dim == 4)
    assert world.data.nefc > 4 * world.data.ncon  # 2 (dim - 1) rows a contact
    measured = world.contact_wrenches(state)
    assert np.all(measured[:, FZ] > 1.0)
    assert np.any(np.abs(measured[:, :2]) > 1e-3)  # the pads carry the box: friction
    expected = reference_contact_wrenches(world, state)
    np.testing.assert_allclose(measured, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_frames_match_the_se3_poses(held: GraspScene) -> None:
    world, state = held.world, held.state
    T_object = world.object_pose()
    R_object, p_object = world.object_frame()
    np.testing.assert_array_equal(R_object, T_object.rotation)
    np.testing.assert_array_equal(p_object, T_object.translation)
    R, p = world.contact_frames(state)
    R_pad, p_pad = world.pad_frames(state)
    for k, contact in enumerate(state.grasp):
        T_contact = T_object * contact.T_object_contact
        np.testing.assert_allclose(R[k], T_contact.rotation, rtol=0, atol=1e-15)
        np.testing.assert_allclose(p[k], T_contact.translation, rtol=0, atol=1e-15)
        T_pad = world.pad_pose(k)
        np.testing.assert_array_equal(R_pad[k], T_pad.rotation)
        np.testing.assert_array_equal(p_pad[k], T_pad.translation)


def test_pad_offsets_are_the_contact_origins_in_the_pad_frames(
    held: GraspScene, grasp_scene: GraspScene
) -> None:
    world, state = held.world, held.state
    T_object = world.object_pose()
    offsets = world.pad_offsets(state)
    assert offsets.shape == (2, 3)
    for k, contact in enumerate(state.grasp):
        expected = (world.pad_pose(k).inverse() * T_object * contact.T_object_contact).translation
        np.testing.assert_allclose(offsets[k], expected, rtol=0, atol=1e-15)
    assert np.abs(offsets).max() > 1e-9  # 50 squeezed cycles moved the pads a little
    # at the grasp the contact frames sit on the pad sites
    initial = grasp_scene.world.pad_offsets(grasp_scene.state)
    np.testing.assert_allclose(initial, 0.0, atol=1e-12)


def test_pad_rotations_are_the_contact_frames_in_the_pad_frames(
    held: GraspScene, grasp_scene: GraspScene
) -> None:
    world, state = held.world, held.state
    T_object = world.object_pose()
    rotations = world.pad_rotations(state)
    assert rotations.shape == (2, 3, 3)
    for k, contact in enumerate(state.grasp):
        expected = (world.pad_pose(k).inverse() * T_object * contact.T_object_contact).rotation
        np.testing.assert_allclose(rotations[k], expected, rtol=0, atol=1e-15)
    assert np.abs(rotations - np.eye(3)).max() > 1e-9  # the squeezed pads turned a little
    initial = grasp_scene.world.pad_rotations(grasp_scene.state)
    np.testing.assert_allclose(initial, np.tile(np.eye(3), (2, 1, 1)), atol=1e-12)


def test_frames_are_copies(held: GraspScene) -> None:
    world, state = held.world, held.state
    body = world.model.body(world.robot.object_body).id
    xpos = world.data.xpos[body].copy()
    R, p = world.object_frame()
    R[0, 0] += 1.0
    p[0] += 1.0
    np.testing.assert_array_equal(world.data.xpos[body], xpos)
    R_pad, p_pad = world.pad_frames(state)
    R_pad[:] = 0.0
    p_pad[:] = 0.0
    assert np.all(world.pad_frames(state)[0].any(axis=(1, 2)))


def test_contact_wrenches_follow_the_grasp(new_grasp_scene: Callable[[], GraspScene]) -> None:
    scene = new_grasp_scene()
    scene.run(20)
    world, state = scene.world, scene.state
    np.testing.assert_allclose(
        world.contact_wrenches(state), reference_contact_wrenches(world, state), atol=1e-12
    )
    state.set_grasp(["right"])  # a new grasp: new measurement arrays
    measured = world.contact_wrenches(state)
    assert measured.shape == (1, 6) and measured[0, FZ] > 0.0
    np.testing.assert_allclose(measured, reference_contact_wrenches(world, state), atol=1e-12)
    state.set_grasp([])
    assert world.contact_wrenches(state).shape == (0, 6)


@pytest.mark.parametrize(
    "U", [contact_wrench_cone(0.6, 0.04, 0.025), friction_pyramid(0.5, unilateral=True)]
)
def test_cone_margins_of_a_fixed_cone_equal_cone_margins(U: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    margins = ConeMargins(U)
    for n in (0, 1, 2, 7):
        W = rng.standard_normal((n, 6))
        W[:, FZ] = np.abs(W[:, FZ])
        for wrenches in (W, -W, W[::-1], np.asfortranarray(W)):
            np.testing.assert_array_equal(margins(wrenches), cone_margins(U, wrenches))


def test_cone_margins_of_a_fixed_cone_validate() -> None:
    U = contact_wrench_cone(0.6, 0.04, 0.025)
    bad = U.copy()
    bad[2, FZ] = 0.0
    with pytest.raises(ConfigurationError, match=r"row 2"):
        ConeMargins(bad)
    margins = ConeMargins(U)
    U[:, FZ] = 1.0  # the cone is a copy
    assert margins(np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]))[0] == pytest.approx(1.0)
    with pytest.raises(ConfigurationError, match=r"shape \(N, 6\)"):
        margins(np.zeros(6))
    with pytest.raises(ConfigurationError, match="finite"):
        margins(np.array([[0.0, 0.0, 1.0, np.nan, 0.0, 0.0]]))


def test_log_columns_keep_their_dtypes_and_copy_arrays() -> None:
    log = Log()
    position = np.zeros(3)
    for k in range(3):
        position[0] = k
        log.append(
            t=0.1 * k,
            iterations=k,
            success=k != 1,
            energy=np.float64(k),
            small=np.float32(k),
            position=position,
            pair=[k, 2 * k],
            mixed=k if k else 0.5,
            reason="" if k != 1 else "solver: max iterations",
        )
    assert log.n == 3 and log.keys()[0] == "t"
    assert log["t"].dtype == np.float64 and log["t"].shape == (3,)
    assert log["iterations"].dtype == np.int64
    assert log["success"].dtype == np.bool_
    np.testing.assert_array_equal(log["success"], [True, False, True])
    assert log["energy"].dtype == np.float64
    assert log["small"].dtype == np.float32
    assert log["mixed"].dtype == np.float64
    np.testing.assert_array_equal(log["position"][:, 0], [0.0, 1.0, 2.0])  # copies, not views
    assert log["pair"].shape == (3, 2)
    # a string column is as wide as its longest value, whichever row has it
    np.testing.assert_array_equal(log["reason"], ["", "solver: max iterations", ""])
    assert log["reason"].dtype == np.dtype("<U22")
    with pytest.raises(
        ConfigurationError, match=r"differ from the first row's: \['reason', 'success'\]"
    ):
        log.append(t=1.0, iterations=3, energy=1.0, small=1.0, position=position, pair=[], mixed=1)
    assert log.n == 3
    with pytest.raises(KeyError, match="no column 'q'"):
        log["q"]


def test_log_array_columns_grow_promote_and_check_shapes() -> None:
    log = Log()
    n = 2500  # beyond the first capacity, twice
    for k in range(n):
        log.append(k=k, row=np.full(2, k, dtype=np.int64))
    np.testing.assert_array_equal(log["k"], np.arange(n))
    np.testing.assert_array_equal(log["row"], np.repeat(np.arange(n), 2).reshape(n, 2))
    assert log["row"].dtype == np.int64
    log.append(row=np.array([0.5, 1.5]), k=n)  # a float row promotes the int column
    assert log["row"].dtype == np.float64 and log.n == n + 1  # (keys in any order)
    assert log["k"][-1] == n
    np.testing.assert_array_equal(log["row"][-2:], [[n - 1, n - 1], [0.5, 1.5]])
    with pytest.raises(ConfigurationError, match=r"column 'row' holds values of shape \(2,\)"):
        log.append(k=0, row=np.zeros(3))
    with pytest.raises(ConfigurationError, match=r"shape \(2,\), got shape \(1,\)"):
        log.append(k=0, row=[1.0])  # no silent broadcast
    assert log.n == n + 1 and log["k"].shape == (n + 1,)  # no partial row
