"""The rigid-body terms of a control tick, in one compiled call (:func:`state_terms`).

After ``pinocchio.computeAllTerms``, :class:`wbc.state.State` reads
everything else a tick needs from views of Pinocchio's data in one kernel:
``M`` (both triangles), ``h``, ``g``, the object pose, each pad's pose,
LOCAL Jacobian, twist and drift, and for each grasp contact its relative
Jacobian ``J_c = J_C − Ad(T⁻¹) J_pad``, velocity, drift and pose error since
the grasp (:func:`grasp_contacts`), stacked over the object Jacobian.
:func:`closed_chain_inertia` gives the object's apparent inertia ``Λ_c``.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel, warms
from .linalg import cholesky, forward_solve, gram_cholesky
from .se3 import homogeneous_into, se3_log


@kernel
def closed_chain_inertia(M: np.ndarray, J: np.ndarray, out: np.ndarray) -> None:
    """Object block of ``(J M⁻¹ Jᵀ)⁻¹`` into ``out``; ``J = [J_c; J_o]``, ``J_o`` its last 6 rows.

    That block is ``(J_o P J_oᵀ)⁻¹`` (inverse of a Schur complement), the
    closed-chain apparent inertia ``Λ_c`` of :attr:`wbc.state.State.object_inertia`.
    With ``M = L Lᵀ`` and ``B = L⁻¹ Jᵀ``, ``J M⁻¹ Jᵀ = BᵀB``; the last 6×6
    diagonal block ``L_oo`` of the Cholesky factor of ``BᵀB`` holds that
    Schur complement as ``L_oo L_ooᵀ``, so ``Λ_c = L_oo⁻ᵀ L_oo⁻¹`` without
    inverting the whole ``m × m`` matrix.

    Args:
        M: Joint-space inertia, symmetric positive definite, ``(nv, nv)``.
        J: Contact Jacobians over the object Jacobian, ``(m, nv)``, ``m ≥ 6``.
        out: Written with ``Λ_c``, symmetric, ``(6, 6)``.

    Raises:
        numpy.linalg.LinAlgError: If ``M`` or ``J M⁻¹ Jᵀ`` is not positive
            definite (``J`` lost rank).
    """
    B = forward_solve(cholesky(M), J.T.copy())  # (nv, m)
    m, nv = J.shape
    # BᵀB by rows of B: each entry summed over k in order, the zeros of B
    # (an arm's rows outside its own contact's columns) skipped
    G = np.zeros((m, m))
    for k in range(nv):
        for i in range(m):
            b = B[k, i]
            if b != 0.0:
                for j in range(i + 1):
                    G[i, j] += b * B[k, j]
    for i in range(m):  # the lower triangle mirrored
        for j in range(i):
            G[j, i] = G[i, j]
    L_oo = gram_cholesky(G)[m - 6 :, m - 6 :].copy()
    identity = np.zeros((6, 6))
    for i in range(6):
        identity[i, i] = 1.0
    W = forward_solve(L_oo, identity)  # L_oo⁻¹
    for i in range(6):  # Wᵀ W, exactly symmetric
        for j in range(i + 1):
            acc = 0.0
            for k in range(6):
                acc += W[k, i] * W[k, j]
            out[i, j] = acc
            out[j, i] = acc


@kernel
def frame_poses(
    pad_rotation: tuple,
    pad_translation: tuple,
    object_rotation: np.ndarray,
    object_translation: np.ndarray,
    T_object: np.ndarray,
    T_pads: np.ndarray,
) -> None:
    """The object's pose ``(4, 4)`` and each pad's ``(P, 4, 4)`` from views of
    ``data.oMf`` (the arguments of :func:`state_terms` of the same names)."""
    homogeneous_into(object_rotation, object_translation, T_object)
    for k in range(T_pads.shape[0]):
        homogeneous_into(pad_rotation[k], pad_translation[k], T_pads[k])


@kernel
def state_terms(
    v: np.ndarray,
    M_upper: np.ndarray,
    nle: np.ndarray,
    gravity: np.ndarray,
    J_world: np.ndarray,
    pad_rotation: tuple,
    pad_translation: tuple,
    joint_acceleration: tuple,
    pad_from_joint: np.ndarray,
    pad_support: np.ndarray,
    object_rotation: np.ndarray,
    object_translation: np.ndarray,
    has_object: bool,
    object_v: int,
    pad_index: np.ndarray,
    T_object_contact: np.ndarray,
    Ad_contact_object: np.ndarray,
    J_contact: np.ndarray,
    M: np.ndarray,
    h: np.ndarray,
    g: np.ndarray,
    T_object: np.ndarray,
    T_pads: np.ndarray,
    J_pads: np.ndarray,
    v_pads: np.ndarray,
    a_pads: np.ndarray,
    J_out: np.ndarray,
    contact_stack: np.ndarray,
    T_world_contact: np.ndarray,
    v_object: np.ndarray,
) -> None:
    r"""Every per-tick term of :class:`wbc.state.State` read off Pinocchio's data.

    The Pinocchio arguments are views of a ``pinocchio.Data`` after
    ``computeAllTerms`` and ``updateFramePlacements``; this replaces three
    Pinocchio calls per pad.
    With ``(R, p)`` the pad's pose and ``(v_c, ω_c)`` column ``c`` of the
    world-frame joint Jacobian ``data.J``, the pad's LOCAL Jacobian column is
    ``(Rᵀ(v_c − p × ω_c), Rᵀω_c)`` on the joints that support the pad and zero
    elsewhere (``getFrameJacobian(…, LOCAL)``); its LOCAL acceleration at
    ``q̈ = 0`` is the parent joint's, ``data.a[j]``, moved to the pad by the
    constant ``Ad(placement⁻¹)`` (``getFrameAcceleration(…, LOCAL)``).

    Args:
        v: Joint velocities ``(nv,)``.
        M_upper, nle, gravity, J_world: ``data.M`` (upper triangle valid),
            ``data.nle``, ``data.g``, ``data.J`` ``(6, nv)``.
        pad_rotation, pad_translation: Per pad, views of ``data.oMf[f].rotation``
            ``(3, 3)`` and ``.translation`` ``(3,)`` (tuples; with no pad,
            tuples of one ignored entry).
        joint_acceleration: Per pad, a view of ``data.a[parent].vector`` ``(6,)``.
        pad_from_joint: Per pad, ``placement.toActionMatrixInverse()`` ``(P, 6, 6)``.
        pad_support: Per pad, which columns of ``v`` move it ``(P, nv)`` bool.
        object_rotation, object_translation: Views of the object frame's
            ``data.oMf`` (any ``(3, 3)`` and ``(3,)`` without an object).
        M, h, g: Written: the symmetric ``M``, copies of ``nle`` and ``gravity``.
        T_object: Written with the object pose ``(4, 4)``.
        T_pads, J_pads, v_pads, a_pads: Written, per pad: pose ``(P, 4, 4)``,
            LOCAL Jacobian ``(P, 6, nv)``, twist ``(P, 6)``, acceleration ``(P, 6)``.
        has_object, object_v, pad_index, T_object_contact, Ad_contact_object,
        J_contact, J_out, T_world_contact, v_object: Those of
            :func:`grasp_contacts`, run on the pad terms above when
            ``has_object``; without an object (no contact) ``J_out``
            ``(6, nv)`` and ``v_object`` are zeroed.
        contact_stack: Written ``(3, 6 k)``: the ``velocity``, ``drift`` and
            ``error`` of :func:`grasp_contacts`.
    """
    n = M_upper.shape[0]
    for i in range(n):
        h[i] = nle[i]
        g[i] = gravity[i]
        for j in range(i, n):
            M[i, j] = M[j, i] = M_upper[i, j]
    frame_poses(
        pad_rotation, pad_translation, object_rotation, object_translation, T_object, T_pads
    )
    for k in range(T_pads.shape[0]):
        R, p, a = pad_rotation[k], pad_translation[k], joint_acceleration[k]
        J = J_pads[k]
        for c in range(n):
            if not pad_support[k, c]:
                for r in range(6):
                    J[r, c] = 0.0
                continue
            vx, vy, vz = J_world[0, c], J_world[1, c], J_world[2, c]
            wx, wy, wz = J_world[3, c], J_world[4, c], J_world[5, c]
            # v − p × ω
            lx = vx - (p[1] * wz - p[2] * wy)
            ly = vy - (p[2] * wx - p[0] * wz)
            lz = vz - (p[0] * wy - p[1] * wx)
            for r in range(3):
                J[r, c] = R[0, r] * lx + R[1, r] * ly + R[2, r] * lz
                J[3 + r, c] = R[0, r] * wx + R[1, r] * wy + R[2, r] * wz
        for r in range(6):
            s = 0.0
            for c in range(n):
                s += J[r, c] * v[c]
            v_pads[k, r] = s
            s = 0.0
            for c in range(6):
                s += pad_from_joint[k, r, c] * a[c]
            a_pads[k, r] = s
    if not has_object:
        J_out[:] = 0.0
        v_object[:] = 0.0
        return
    grasp_contacts(
        T_object, v, object_v, T_pads, J_pads, v_pads, a_pads, pad_index, T_object_contact,
        Ad_contact_object, J_contact, J_out, contact_stack[0], contact_stack[1],
        contact_stack[2], T_world_contact, v_object,
    )  # fmt: skip


@kernel
def contact_terms(
    Ad_inv: np.ndarray,
    Ad_contact_object: np.ndarray,
    J_contact: np.ndarray,
    J_pad: np.ndarray,
    v_pad: np.ndarray,
    a_pad: np.ndarray,
    v_object: np.ndarray,
    J_out: np.ndarray,
    velocity_out: np.ndarray,
    drift_out: np.ndarray,
) -> None:
    r"""Relative Jacobian, twist and drift of a grasp contact (:class:`wbc.state.ContactTerms`).

    With ``Ad = Ad(M⁻¹)`` mapping pad twists into the contact frame,
    ``v_p = Ad v_pad`` and ``ν = Ad_co v_obj − v_p``:

    .. math::

        J = J_C − Ad\,J_{pad}, \qquad
        \dot J v = ν \times v_p − Ad\, a_{pad}

    (``×`` the motion cross product, twists linear part first).

    Args:
        Ad_inv: ``Ad(M⁻¹)`` ``(6, 6)``, ``M`` the contact frame in the pad frame.
        Ad_contact_object: ``Ad(T_object_contact⁻¹)`` ``(6, 6)``.
        J_contact: Jacobian of the contact frame on the object ``(6, nv)``.
        J_pad: Pad Jacobian (local frame) ``(6, nv)``.
        v_pad: Pad twist (local frame) ``(6,)``.
        a_pad: Pad spatial acceleration at ``q̈ = 0`` (local frame) ``(6,)``.
        v_object: Object free-flyer twist (local frame) ``(6,)``.
        J_out: Written with ``J`` ``(6, nv)``.
        velocity_out: Written with ``ν`` ``(6,)``.
        drift_out: Written with ``J̇ v`` ``(6,)``.
    """
    # loops, not `@`: on 6-vectors a BLAS call costs more than its arithmetic
    v_p, nu, drift = np.empty(6), np.empty(6), np.empty(6)
    for r in range(6):
        vp, vo, ap = 0.0, 0.0, 0.0
        for c in range(6):
            vp += Ad_inv[r, c] * v_pad[c]
            vo += Ad_contact_object[r, c] * v_object[c]
            ap += Ad_inv[r, c] * a_pad[c]
        v_p[r], nu[r], drift[r] = vp, vo - vp, -ap
    # ν × v_p = (ω_ν × v_p,lin + v_ν × ω_p, ω_ν × ω_p)
    v1, w1, v2, w2 = nu[:3], nu[3:], v_p[:3], v_p[3:]
    drift[0] += w1[1] * v2[2] - w1[2] * v2[1] + v1[1] * w2[2] - v1[2] * w2[1]
    drift[1] += w1[2] * v2[0] - w1[0] * v2[2] + v1[2] * w2[0] - v1[0] * w2[2]
    drift[2] += w1[0] * v2[1] - w1[1] * v2[0] + v1[0] * w2[1] - v1[1] * w2[0]
    drift[3] += w1[1] * w2[2] - w1[2] * w2[1]
    drift[4] += w1[2] * w2[0] - w1[0] * w2[2]
    drift[5] += w1[0] * w2[1] - w1[1] * w2[0]
    for r in range(6):
        for c in range(J_pad.shape[1]):
            s = J_contact[r, c]
            for i in range(6):
                s -= Ad_inv[r, i] * J_pad[i, c]
            J_out[r, c] = s
        velocity_out[r] = nu[r]
        drift_out[r] = drift[r]


@kernel
def grasp_contacts(
    T_world_object: np.ndarray,
    v: np.ndarray,
    object_v: int,
    T_pads: np.ndarray,
    J_pads: np.ndarray,
    v_pads: np.ndarray,
    a_pads: np.ndarray,
    pad_index: np.ndarray,
    T_object_contact: np.ndarray,
    Ad_contact_object: np.ndarray,
    J_contact: np.ndarray,
    J_out: np.ndarray,
    velocity: np.ndarray,
    drift: np.ndarray,
    error: np.ndarray,
    T_world_contact: np.ndarray,
    v_object: np.ndarray,
) -> None:
    r"""Object twist and Jacobian, and every grasp contact's terms (:class:`wbc.state.State`).

    The object rows ``J_out[6k:]`` map ``v`` to ``(ṗ, ω)`` in the world
    frame: ``R`` on the free-flyer's linear and angular velocities (index
    ``object_v``). For contact ``j`` on pad ``p = pad_index[j]``, with
    ``T_C = T_o T_oc`` and ``M = T_p⁻¹ T_C``, :func:`contact_terms` with
    ``Ad(M⁻¹) = [[Rᵀ, −Rᵀ[t]×], [0, Rᵀ]]`` gives rows ``6j:6j+6`` of
    ``J_out``, ``velocity`` and ``drift``, and ``error`` holds ``log6(M)``.

    Args:
        T_world_object: Object pose ``(4, 4)``.
        v: Joint velocities ``(nv,)``.
        object_v: Index of the object free-flyer in ``v``.
        T_pads, J_pads, v_pads, a_pads: Per pad: pose ``(P, 4, 4)``, LOCAL
            Jacobian ``(P, 6, nv)``, twist ``(P, 6)``, acceleration at
            ``q̈ = 0`` ``(P, 6)``.
        pad_index: Pad of each contact ``(k,)``.
        T_object_contact: Contact frames in the object frame ``(k, 4, 4)``.
        Ad_contact_object: ``Ad(T_oc⁻¹)`` ``(k, 6, 6)``.
        J_contact: Jacobians of the contact frames on the object ``(k, 6, nv)``.
        J_out: Written ``(6 k + 6, nv)``.
        velocity, drift, error: Written ``(6 k,)``.
        T_world_contact: Written ``(k, 4, 4)``.
        v_object: Written ``(6,)``.
    """
    nv = v.shape[0]
    k = pad_index.shape[0]
    i = object_v
    o = 6 * k
    for r in range(6):
        for c in range(nv):
            J_out[o + r, c] = 0.0
    for r in range(3):
        lin = 0.0
        ang = 0.0
        for c in range(3):
            J_out[o + r, i + c] = T_world_object[r, c]
            J_out[o + 3 + r, i + 3 + c] = T_world_object[r, c]
            lin += T_world_object[r, c] * v[i + c]
            ang += T_world_object[r, c] * v[i + 3 + c]
        v_object[r] = lin
        v_object[3 + r] = ang
    v_local = v[i : i + 6].copy()
    M = np.zeros((4, 4))
    M[3, 3] = 1.0
    Ad_inv = np.zeros((6, 6))
    for j in range(k):
        p = pad_index[j]
        T_c = T_world_contact[j]
        T_oc = T_object_contact[j]
        for r in range(4):
            for c in range(4):
                T_c[r, c] = (
                    T_world_object[r, 0] * T_oc[0, c]
                    + T_world_object[r, 1] * T_oc[1, c]
                    + T_world_object[r, 2] * T_oc[2, c]
                    + T_world_object[r, 3] * T_oc[3, c]
                )
        T_p = T_pads[p]
        for r in range(3):
            for c in range(3):
                M[r, c] = T_p[0, r] * T_c[0, c] + T_p[1, r] * T_c[1, c] + T_p[2, r] * T_c[2, c]
            M[r, 3] = (
                T_p[0, r] * (T_c[0, 3] - T_p[0, 3])
                + T_p[1, r] * (T_c[1, 3] - T_p[1, 3])
                + T_p[2, r] * (T_c[2, 3] - T_p[2, 3])
            )
        t0, t1, t2 = M[0, 3], M[1, 3], M[2, 3]
        for r in range(3):
            for c in range(3):
                Ad_inv[r, c] = M[c, r]
                Ad_inv[3 + r, 3 + c] = M[c, r]
            # −Rᵀ [t]×, row r: −(M[:, r]ᵀ [t]×)
            a0, a1, a2 = M[0, r], M[1, r], M[2, r]
            Ad_inv[r, 3] = -(a1 * t2 - a2 * t1)
            Ad_inv[r, 4] = -(a2 * t0 - a0 * t2)
            Ad_inv[r, 5] = -(a0 * t1 - a1 * t0)
        rows = slice(6 * j, 6 * j + 6)
        contact_terms(
            Ad_inv,
            Ad_contact_object[j],
            J_contact[j],
            J_pads[p],
            v_pads[p],
            a_pads[p],
            v_local,
            J_out[rows],
            velocity[rows],
            drift[rows],
        )
        se3_log(M, error[rows])


@warms
def _warm_up() -> None:
    e = np.eye(6)
    closed_chain_inertia(e, e, e.copy())
    # the types of a two-pad robot's call (wbc.state.State): Eigen's column-major
    # views of Pinocchio's data, the velocity read-only; another number of pads
    # compiles when its first State is built
    nv, P = 8, 2
    R, p, a = np.asfortranarray(np.eye(3)), np.zeros(3), np.zeros(6)
    v = np.zeros(nv)
    v.setflags(write=False)
    M_upper, J_world = np.asfortranarray(np.eye(nv)), np.asfortranarray(np.zeros((6, nv)))
    rotations, translations = (R, R), (p, p)
    T_object, T_pads = np.eye(4), np.zeros((P, 4, 4))
    state_terms(
        v, M_upper, np.zeros(nv), np.zeros(nv), J_world, rotations, translations, (a, a),
        np.zeros((P, 6, 6)), np.ones((P, nv), dtype=np.bool_), R, p, False, 0,
        np.zeros(0, dtype=np.int64), np.zeros((0, 4, 4)), np.zeros((0, 6, 6)),
        np.zeros((0, 6, nv)), np.empty((nv, nv)), np.empty(nv), np.empty(nv), T_object,
        T_pads, np.empty((P, 6, nv)), np.empty((P, 6)), np.empty((P, 6)), np.empty((6, nv)),
        np.empty((3, 0)), np.empty((0, 4, 4)), np.empty(6),
    )  # fmt: skip
    frame_poses(rotations, translations, R, p, T_object, T_pads)
