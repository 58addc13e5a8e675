"""What MuJoCo says of a grasp: each pad's wrench on the object, and how far
each contact frame slid and turned on its pad.

The ground truth that judges a run (:class:`wbc.world.MujocoWorld`'s
``contact_wrenches``, ``pad_offsets`` and ``pad_rotations``, logged each
cycle and turned into cone margins, squeeze and slip after it), never what
drives the controller. A grasp's contact frames ``C_k`` are fixed to the
object since the grasp (:meth:`wbc.state.State.set_grasp`), so each is placed
by MuJoCo's object pose, ``R = R_o R_oc``, ``p = R_o p_oc + p_o``, and
compared with its pad's site.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .jit import kernel, warms
from .linalg import matmul, matvec
from .state import GraspContact


@dataclass(frozen=True)
class GraspGeometry:
    """What :class:`wbc.world.MujocoWorld` measures a grasp with, as arrays and look-ups.

    Attributes:
        rotations: ``R_oc`` of each contact frame in the object frame, ``(k, 3, 3)``.
        translations: ``p_oc`` of each contact frame in the object frame, ``(k, 3)`` [m].
        slot: Per geom id, the index of its pad's contact in the grasp, ``-1``
            for a geom that is not a grasping pad, ``(ngeom,)``.
        site_ids: MuJoCo site id of each contact's pad, ``(k,)``.
    """

    rotations: np.ndarray
    translations: np.ndarray
    slot: np.ndarray
    site_ids: np.ndarray

    @classmethod
    def of(
        cls,
        grasp: tuple[GraspContact, ...],
        pad_geom_ids: dict[str, int],
        pad_site_ids: dict[str, int],
        n_geoms: int,
    ) -> GraspGeometry:
        slot = np.full(n_geoms, -1, dtype=np.int64)
        for k, c in enumerate(grasp):
            slot[pad_geom_ids[c.pad.name]] = k
        return cls(
            rotations=np.array([c.T_object_contact.rotation for c in grasp]).reshape(-1, 3, 3),
            translations=np.array([c.T_object_contact.translation for c in grasp]).reshape(-1, 3),
            slot=slot,
            site_ids=np.array([pad_site_ids[c.pad.name] for c in grasp], dtype=int),
        )


@kernel
def measured_contact_wrenches(
    geom: np.ndarray,
    efc_address: np.ndarray,
    dim: np.ndarray,
    friction: np.ndarray,
    frame: np.ndarray,
    pos: np.ndarray,
    efc_force: np.ndarray,
    pyramidal: bool,
    slot: np.ndarray,
    is_object: np.ndarray,
    R_object: np.ndarray,
    p_object: np.ndarray,
    R_oc: np.ndarray,
    p_oc: np.ndarray,
    out: np.ndarray,
) -> None:
    r"""Wrench of each grasping pad on the object from MuJoCo's contacts.

    What :meth:`wbc.world.MujocoWorld.contact_wrenches` measures.

    For each active MuJoCo contact between a pad geom and an object geom: its
    force in the contact frame as ``mj_contactForce`` gives it (the
    ``efc_force`` rows of an elliptic cone as they are, a pyramid decoded as
    ``f_n = Σ p_i``, ``f_{t,j} = μ_j (p_{2j} − p_{2j+1})``), flipped to act on
    the object, rotated to world axes, moved to the origin of its grasp
    contact frame ``C_k`` (``R = R_o R_oc``, ``p = R_o p_oc + p_o``) and summed
    per pad; ``out[k]`` is that sum in ``C_k`` axes, force first.

    Args:
        geom, efc_address, dim, friction, frame, pos: The ``MjData.contact``
            fields of the ``ncon`` contacts.
        efc_force: ``MjData.efc_force``.
        pyramidal: Whether the model's friction cones are pyramids.
        slot: Per geom id, the index of its pad in the grasp, ``-1`` if none.
        is_object: Per geom id, whether it belongs to the object.
        R_object, p_object: World pose of the object body.
        R_oc, p_oc: Contact frames in the object frame ``(k, 3, 3)``, ``(k, 3)``.
        out: Written with the wrenches ``(k, 6)`` [N, N·m].
    """
    k_count = out.shape[0]
    world = np.zeros((k_count, 6))
    origin = np.empty((k_count, 3))
    for k in range(k_count):
        o = matvec(R_object, p_oc[k])
        for c in range(3):
            origin[k, c] = o[c] + p_object[c]
    local = np.empty(6)
    for i in range(geom.shape[0]):
        g1, g2 = geom[i, 0], geom[i, 1]
        if slot[g1] >= 0 and is_object[g2]:
            k, sign = slot[g1], 1.0
        elif slot[g2] >= 0 and is_object[g1]:
            k, sign = slot[g2], -1.0
        else:
            continue
        adr, d = efc_address[i], dim[i]
        if adr < 0:  # excluded from the constraint solver: no force
            continue
        local[:] = 0.0
        if pyramidal and d > 1:
            for j in range(2 * (d - 1)):
                local[0] += efc_force[adr + j]
            for j in range(d - 1):
                edges = efc_force[adr + 2 * j] - efc_force[adr + 2 * j + 1]
                local[j + 1] = friction[i, j] * edges
        else:
            for j in range(d):
                local[j] = efc_force[adr + j]
        # frame rows are (normal, tangent 1, tangent 2): v_world = frameᵀ v
        f = np.zeros(3)
        tau = np.zeros(3)
        for r in range(3):
            for c in range(3):
                f[c] += sign * frame[i, 3 * r + c] * local[r]
                tau[c] += sign * frame[i, 3 * r + c] * local[3 + r]
        a = pos[i] - origin[k]
        world[k, 0] += f[0]
        world[k, 1] += f[1]
        world[k, 2] += f[2]
        world[k, 3] += tau[0] + a[1] * f[2] - a[2] * f[1]
        world[k, 4] += tau[1] + a[2] * f[0] - a[0] * f[2]
        world[k, 5] += tau[2] + a[0] * f[1] - a[1] * f[0]
    for k in range(k_count):
        R = matmul(R_object, R_oc[k])
        for c in range(3):
            out[k, c] = R[0, c] * world[k, 0] + R[1, c] * world[k, 1] + R[2, c] * world[k, 2]
            out[k, 3 + c] = R[0, c] * world[k, 3] + R[1, c] * world[k, 4] + R[2, c] * world[k, 5]


@kernel
def pad_offsets(
    R_object: np.ndarray,
    p_object: np.ndarray,
    p_oc: np.ndarray,
    site_xmat: np.ndarray,
    site_xpos: np.ndarray,
    site_ids: np.ndarray,
    out: np.ndarray,
) -> None:
    """``R_padᵀ (R_o p_oc + p_o − p_pad)`` per grasp contact.

    What :meth:`wbc.world.MujocoWorld.pad_offsets` measures.

    Args:
        R_object, p_object: World pose of the object body.
        p_oc: Contact frame origins in the object frame ``(k, 3)``.
        site_xmat, site_xpos: ``MjData.site_xmat`` ``(nsite, 9)`` and ``site_xpos``.
        site_ids: The pad site of each contact ``(k,)``.
        out: Written with the offsets ``(k, 3)`` [m].
    """
    for k in range(out.shape[0]):
        s = site_ids[k]
        d = matvec(R_object, p_oc[k]) + p_object - site_xpos[s]
        for c in range(3):  # R_padᵀ d, R_pad row-major in site_xmat
            out[k, c] = (
                site_xmat[s, c] * d[0] + site_xmat[s, 3 + c] * d[1] + site_xmat[s, 6 + c] * d[2]
            )


@kernel
def pad_rotations(
    R_object: np.ndarray,
    R_oc: np.ndarray,
    site_xmat: np.ndarray,
    site_ids: np.ndarray,
    out: np.ndarray,
) -> None:
    """``R_padᵀ R_o R_oc`` per grasp contact.

    What :meth:`wbc.world.MujocoWorld.pad_rotations` measures.

    Args:
        R_object: World rotation of the object body ``(3, 3)``.
        R_oc: Contact frame rotations in the object frame ``(k, 3, 3)``.
        site_xmat: ``MjData.site_xmat`` ``(nsite, 9)``.
        site_ids: The pad site of each contact ``(k,)``.
        out: Written with the rotations ``(k, 3, 3)``.
    """
    for k in range(out.shape[0]):
        s = site_ids[k]
        R_c = matmul(R_object, R_oc[k])
        for i in range(3):  # (R_padᵀ R_c)[i, j] = Σ_r R_pad[r, i] R_c[r, j]
            for j in range(3):
                out[k, i, j] = (
                    site_xmat[s, i] * R_c[0, j]
                    + site_xmat[s, 3 + i] * R_c[1, j]
                    + site_xmat[s, 6 + i] * R_c[2, j]
                )


@warms
def _warm_up() -> None:
    # MjData.contact's fields are strided views of one record array (layout "A")
    z1 = np.zeros(6)
    ints, reals = np.zeros((2, 4), dtype=np.int32), np.zeros((2, 20))
    measured_contact_wrenches(
        ints[:, :2], ints[:, 2], ints[:, 3], reals[:, :5], reals[:, 5:14], reals[:, 14:17],
        z1, False, np.full(1, -1, dtype=np.int64), np.zeros(1, dtype=np.bool_), np.eye(3),
        z1[:3], np.eye(3)[None].copy(), np.zeros((1, 3)), np.zeros((1, 6)),
    )  # fmt: skip
    pad_offsets(np.eye(3), z1[:3], np.zeros((1, 3)), np.zeros((1, 9)), np.zeros((1, 3)),
                np.zeros(1, dtype=np.int64), np.zeros((1, 3)))  # fmt: skip
    pad_rotations(np.eye(3), np.eye(3)[None].copy(), np.zeros((1, 9)),
                  np.zeros(1, dtype=np.int64), np.zeros((1, 3, 3)))  # fmt: skip
