r"""Compiled kernels of the control cycle (Numba).

A control cycle is paid in Python calls: a NumPy or LAPACK call on these
matrix sizes (6 to 50) costs 1 to 3 µs, nearly all of it call overhead, and a
cycle written in NumPy makes a few hundred of them. Each kernel here fuses one
chain of such calls into a single compiled call (about 0.2 µs of dispatch plus
the arithmetic). They are the hot parts of quantities defined and documented
where they are used:

* :func:`closed_chain_inertia`: :attr:`wbc.state.State.object_inertia`;
* :func:`impedance_terms`: the damping design of
  :func:`wbc.damping.damping_from_ratio` and the acceleration of
  :class:`wbc.tasks.ObjectImpedance`;
* :func:`null_space_projector`: :meth:`wbc.tasks.Posture.projector`;
* :func:`dynamics_rows`, :func:`grasp_rows` and :func:`equality_rows`
  (both in one call): the torque map and the equality rows of
  :class:`wbc.formulation.Formulation`;
* :func:`state_terms` (with :func:`grasp_contacts`): the rigid-body terms,
  the object and the grasp-contact terms of :class:`wbc.state.State`;
* one tick of a built-in task or constraint: :func:`object_impedance`,
  :func:`posture`, :func:`pad_pose` (:class:`wbc.tasks.PadPose`),
  :func:`add_block` (:class:`wbc.tasks.InternalForce`),
  :func:`tank_tick` (with :func:`tank_row`), :func:`book_energy`, :func:`tank_step`,
  (:class:`wbc.constraints.EnergyTank`), :func:`torque_rows`
  (:class:`wbc.constraints.TorqueLimits`)
  and :func:`gate_energy` (:class:`wbc.tank.EnergyGate`);
* :func:`affine`: the torque map :meth:`wbc.layout.Context.torques`;
* :func:`reset_cost`: the cost before the tasks add theirs (:class:`wbc.formulation.Formulation`);
* SE(3) algebra: :func:`log3`, :func:`pose_error`, :func:`se3_log`,
  :func:`se3_exp`, :func:`se3_interpolate`, :func:`se3_is_approx`, and
  :func:`symmetric_eigen` for small symmetric matrices.

The QP solvers' own kernels (the KKT residuals, the active-set shortcut's
working-set solve, OSQP's sparse values) live beside their callers in
:mod:`wbc.solvers`, with this module's decorator, and each solver warms its own.

``tests/test_kernels.py`` checks each against its NumPy or Pinocchio
definition; the task kernels are checked through their tasks
(``tests/test_tasks.py``, ``tests/test_formulation.py``). The
kernels take and return float64 arrays and do no input checking: their
callers validate what users pass. A matrix that should be positive definite
and is not raises :class:`numpy.linalg.LinAlgError`, as NumPy would.

Compiled code is cached on disk (``cache=True``, in ``__pycache__`` beside
this file), so only the first run on a machine pays the compilation (about
20 s). The kernels may reorder sums and fuse multiply-adds (Numba's
``fastmath`` flags ``reassoc`` and ``contract`` only, so that LLVM can
vectorise the reductions): results differ from a strict left-to-right
evaluation by round-off, while NaN and inf keep their IEEE meaning, on which
the finiteness checks and the Cholesky pivot tests rely. They keep the GIL
(no ``nogil``): each runs for microseconds, and releasing and taking the GIL
back would add about 40 ns to every call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_jit = njit(cache=True, fastmath={"reassoc", "contract"})


@_jit
def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` in loops: on 6 × 6 blocks a BLAS call costs more than the arithmetic
    (from about 18 × 20 on, BLAS is faster)."""
    n, k = A.shape
    m = B.shape[1]
    out = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            for j in range(m):
                out[i, j] += a * B[p, j]
    return out


@_jit
def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` in loops (see :func:`_mm`), each row summed in column order."""
    out = np.zeros(A.shape[0])
    affine(A, x, out, out)
    return out


@_jit
def _copy_vector(src: np.ndarray, out: np.ndarray) -> None:
    """``out[:] = src`` for vectors of one length, entry by entry.

    A slice assignment from an array compiles NumPy's shape-mismatch message
    (string formatting: seconds of compile time per kernel); the callers
    guarantee the shapes, so these loops have no check to compile.
    """
    for i in range(src.shape[0]):
        out[i] = src[i]


@_jit
def _copy_matrix(src: np.ndarray, out: np.ndarray) -> None:
    """``out[:, :] = src`` for matrices of one shape (see :func:`_copy_vector`)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            out[i, j] = src[i, j]


@_jit
def _cholesky_into(A: np.ndarray, L: np.ndarray, floor: float) -> bool:
    """Lower Cholesky factor of ``A`` into the zeroed ``L``; False if a pivot is ``≤ floor``."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > floor:  # also catches NaN
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@_jit
def _cholesky(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of a symmetric positive definite ``A`` (its lower triangle).

    Written out rather than ``np.linalg.cholesky``, whose compiled wrapper
    costs about 1 µs a call on top of LAPACK for these sizes.

    Raises:
        numpy.linalg.LinAlgError: If ``A`` is not positive definite.
    """
    L = np.zeros(A.shape)
    if not _cholesky_into(A, L, 0.0):
        raise np.linalg.LinAlgError("matrix is not positive definite")
    return L


@_jit
def _gram_cholesky(A: np.ndarray) -> np.ndarray:
    """:func:`_cholesky` of a Gram matrix ``A = B Bᵀ``, whose pivots are exactly
    zero only in exact arithmetic when ``B`` loses rank: a pivot at or below
    ``1e-12`` times the largest diagonal entry counts as zero.

    Raises:
        numpy.linalg.LinAlgError: If ``B`` has (numerically) lost rank.
    """
    L = np.zeros(A.shape)
    if not _gram_cholesky_into(A, L):
        raise np.linalg.LinAlgError("matrix is not positive definite (rank loss)")
    return L


@_jit
def _gram_cholesky_into(A: np.ndarray, L: np.ndarray) -> bool:
    """:func:`_gram_cholesky` into the zeroed ``L``; False on a rank loss."""
    scale = 0.0
    for i in range(A.shape[0]):
        scale = max(scale, A[i, i])
    return _cholesky_into(A, L, 1e-12 * scale)


@_jit
def _forward_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``L⁻¹ B`` for a lower-triangular ``L``; ``B`` is ``(n, m)``."""
    n, m = B.shape
    X = B.copy()
    for i in range(n):  # row by row (contiguous rows, no temporaries)
        for k in range(i):
            a = L[i, k]
            if a != 0.0:  # the zero blocks of a block-diagonal M or a sparse H
                for c in range(m):
                    X[i, c] -= a * X[k, c]
        d = 1.0 / L[i, i]
        for c in range(m):
            X[i, c] *= d
    return X


@_jit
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
    B = _forward_solve(_cholesky(M), J.T.copy())  # (nv, m)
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
    L_oo = _gram_cholesky(G)[m - 6 :, m - 6 :].copy()
    W = _forward_solve(L_oo, np.eye(6))  # L_oo⁻¹
    for i in range(6):  # Wᵀ W, exactly symmetric
        for j in range(i + 1):
            acc = 0.0
            for k in range(6):
                acc += W[k, i] * W[k, j]
            out[i, j] = acc
            out[j, i] = acc


@_jit
def symmetric_eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition ``A = V diag(w) Vᵀ`` of a symmetric ``A`` (``V`` orthonormal).

    Cyclic Jacobi rotations (Golub & Van Loan §8.5), for the small matrices
    of the control cycle (6×6: a few sweeps, about 3 µs, where LAPACK's
    ``dsyevd`` through ``np.linalg.eigh`` costs more). Unsorted; the
    iteration stops when the off-diagonal part is below 1e-15 of ``‖A‖``.
    """
    V = np.eye(A.shape[0])
    return _jacobi(A.copy(), V), V


@_jit
def symmetric_eigen_from(A: np.ndarray, V: np.ndarray) -> np.ndarray:
    """:func:`symmetric_eigen` started from a guess ``V`` of the eigenvectors.

    ``V`` (square, near orthonormal: the eigenvectors of a nearby matrix,
    such as the same matrix one control tick earlier) is orthonormalised
    (modified Gram–Schmidt), the Jacobi rotations then act on ``Vᵀ A V``,
    which is almost diagonal: a sweep or two instead of several. On return
    ``V`` holds the eigenvectors, ``A = V diag(w) Vᵀ``; returns ``w``.
    """
    n = A.shape[0]
    for j in range(n):
        for k in range(j):
            s = 0.0
            for i in range(n):
                s += V[i, k] * V[i, j]
            for i in range(n):
                V[i, j] -= s * V[i, k]
        s = 0.0
        for i in range(n):
            s += V[i, j] * V[i, j]
        s = 1.0 / np.sqrt(s)
        for i in range(n):
            V[i, j] *= s
    return _jacobi(_mm(_mm(V.T, A), V), V)


@_jit
def _jacobi(a: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Cyclic Jacobi rotations on the symmetric ``a`` (overwritten) until its
    off-diagonal part is below 1e-15 of its norm, accumulated into ``V``
    (``V ← V J₁ J₂ …``); returns the diagonal."""
    n = a.shape[0]
    total = 0.0
    for i in range(n):
        for j in range(n):
            total += a[i, j] * a[i, j]
    for _ in range(50):
        off = 0.0
        for p in range(n - 1):
            for q in range(p + 1, n):
                off += a[p, q] * a[p, q]
        if off <= 1e-30 * total:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # A J
                    akp, akq = a[k, p], a[k, q]
                    a[k, p], a[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):  # Jᵀ (A J)
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k], a[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(n):  # V J
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p], V[k, q] = c * vkp - s * vkq, s * vkp + c * vkq
    w = np.empty(n)
    for i in range(n):
        w[i] = a[i, i]
    return w


@_jit
def impedance_terms(
    K: np.ndarray,
    Lambda: np.ndarray,
    zeta: float,
    e: np.ndarray,
    e_dot: np.ndarray,
    basis: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Damping of ratio ``ζ`` and the acceleration ``Λ⁻¹ (K e + D ė)``.

    With ``Λ = L Lᵀ`` and ``L⁻¹ K L⁻ᵀ = W diag(ω²) Wᵀ``,
    ``D = 2 ζ L W diag(ω) Wᵀ Lᵀ`` (double diagonalisation,
    :func:`wbc.damping.damping_from_ratio`).

    Args:
        K: Stiffness, symmetric positive semi-definite, ``(n, n)``.
        Lambda: Inertia, symmetric positive definite, ``(n, n)``.
        zeta: Damping ratio ``ζ ≥ 0``.
        e: Error ``(n,)``.
        e_dot: Error rate ``(n,)``.
        basis: Guess of ``W`` ``(n, n)``, orthonormal (the identity, or the
            ``W`` of the previous control tick: ``Λ`` and ``K`` change
            little between ticks, so the eigen-decomposition starts almost
            done, :func:`symmetric_eigen_from`); overwritten with ``W``.

    Returns:
        ``(D, Λ⁻¹ (K e + D ė))``.
    """
    n = K.shape[0]
    L = _cholesky(Lambda)
    Li = np.zeros((n, n))  # L⁻¹ by forward substitution (L is lower triangular)
    for c in range(n):
        for i in range(n):
            s = 1.0 if i == c else 0.0
            for k in range(i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    K_tilde = _mm(_mm(Li, K), Li.T)
    omega2 = symmetric_eigen_from(0.5 * (K_tilde + K_tilde.T), basis)
    LW = _mm(L, basis)
    scale = 2.0 * zeta * np.sqrt(np.maximum(omega2, 0.0))
    D = _mm(LW * scale, LW.T)
    D = 0.5 * (D + D.T)
    wrench = _mv(K, e) + _mv(D, e_dot)
    return D, _mv(Li.T, _mv(Li, wrench))


@_jit
def null_space_projector(J: np.ndarray) -> np.ndarray:
    """``N = I − Jᵀ (J Jᵀ)⁻¹ J`` for a ``J`` of full row rank, ``(nv, nv)``.

    Raises:
        numpy.linalg.LinAlgError: If ``J Jᵀ`` is not positive definite (rank loss).
    """
    N = np.zeros((J.shape[1], J.shape[1]))
    if not _null_space_projector_into(J, N):
        raise np.linalg.LinAlgError("matrix is not positive definite (rank loss)")
    return N


@_jit
def _null_space_projector_into(J: np.ndarray, N: np.ndarray) -> bool:
    """:func:`null_space_projector` into the zero ``N``; False (``N`` untouched)
    if ``J`` has (numerically) lost row rank (:func:`_gram_cholesky`'s test)."""
    m, nv = J.shape
    # with J Jᵀ = L Lᵀ and Y = L⁻¹J, Jᵀ(JJᵀ)⁻¹J = YᵀY = Σ_k y_k y_kᵀ over Y's rows:
    # rank-one updates along contiguous rows, and N exactly symmetric
    JJt = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = 0.0
            for k in range(nv):
                acc += J[i, k] * J[j, k]
            JJt[i, j] = acc
            JJt[j, i] = acc
    L = np.zeros((m, m))
    if not _gram_cholesky_into(JJt, L):
        return False
    Y = _forward_solve(L, J)
    for k in range(m):
        for a in range(nv):
            y = Y[k, a]
            if y != 0.0:
                for b in range(nv):
                    N[a, b] -= y * Y[k, b]
    for a in range(nv):
        N[a, a] += 1.0
    return True


@_jit
def _homogeneous_into(R: np.ndarray, p: np.ndarray, T: np.ndarray) -> None:
    """``T ← [[R, p], [0, 1]]`` ``(4, 4)``."""
    for r in range(3):
        for c in range(3):
            T[r, c] = R[r, c]
        T[r, 3] = p[r]
        T[3, r] = 0.0
    T[3, 3] = 1.0


@_jit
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
    _homogeneous_into(object_rotation, object_translation, T_object)
    for k in range(T_pads.shape[0]):
        R, p, a = pad_rotation[k], pad_translation[k], joint_acceleration[k]
        _homogeneous_into(R, p, T_pads[k])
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


@_jit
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


@_jit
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


@_jit
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of both vectors is finite (one call for ``q`` and ``v``)."""
    return finite(a) and finite(b)


@_jit
def finite(v: np.ndarray) -> bool:
    """Whether every entry of a vector is finite."""
    for i in range(v.shape[0]):  # noqa: SIM110 - a generator does not compile in nopython mode
        if not np.isfinite(v[i]):
            return False
    return True


@_jit
def log3(R: np.ndarray, out: np.ndarray) -> None:
    r"""Rotation vector ``ω = log(R)`` into ``out`` ``(3,)``, ``‖ω‖ ≤ π`` (``pin.log3``).

    ``θ = atan2(‖vee(R − Rᵀ)‖/2, (tr R − 1)/2)`` is accurate at every angle;
    ``ω = θ/sin θ · vee(R − Rᵀ)/2`` (a Taylor series below 1e-3 rad), and
    near ``θ = π`` the axis comes from the symmetric part
    ``R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ``, its sign from ``vee(R − Rᵀ)``.
    """
    s0 = 0.5 * (R[2, 1] - R[1, 2])
    s1 = 0.5 * (R[0, 2] - R[2, 0])
    s2 = 0.5 * (R[1, 0] - R[0, 1])
    sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)  # sin θ
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos θ
    theta = np.arctan2(sn, c)
    if c > -0.99:
        t2 = theta * theta
        f = 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0 if theta < 1e-3 else theta / sn
        out[0], out[1], out[2] = f * s0, f * s1, f * s2
        return
    k = 0  # the column of a aᵀ with the largest diagonal entry
    for j in range(1, 3):
        if R[j, j] > R[k, k]:
            k = j
    a = np.empty(3)
    for r in range(3):
        a[r] = 0.5 * (R[r, k] + R[k, r]) - (c if r == k else 0.0)
    norm = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if a[0] * s0 + a[1] * s1 + a[2] * s2 < 0.0:
        norm = -norm
    for r in range(3):
        out[r] = theta * a[r] / norm


@_jit
def pose_error(T: np.ndarray, T_target: np.ndarray, out: np.ndarray) -> None:
    """``(p − p_d, log3(R R_dᵀ))`` of two homogeneous poses into ``out`` ``(6,)``."""
    for r in range(3):
        out[r] = T[r, 3] - T_target[r, 3]
    R = np.empty((3, 3))
    for r in range(3):
        for col in range(3):
            R[r, col] = (
                T[r, 0] * T_target[col, 0] + T[r, 1] * T_target[col, 1] + T[r, 2] * T_target[col, 2]
            )
    log3(R, out[3:])


@_jit
def dynamics_rows(
    M: np.ndarray,
    h: np.ndarray,
    J_contacts: np.ndarray,
    rows: np.ndarray,
    sign: float,
    out: np.ndarray,
    offset: np.ndarray,
) -> None:
    """Rows ``i`` of ``M q̈ + h − J_cᵀ λ``, affine in ``x = (q̈, λ)`` (:mod:`wbc.formulation`).

    Row ``r`` of ``out`` is ``[M_i, −(J_cᵀ)_i]`` and ``offset[r] = sign · h_i``
    for ``i = rows[r]``: with ``sign = 1`` the torque map of the actuated rows
    (``τ = out x + offset``), with ``sign = −1`` the unactuated rows
    ``out x = offset``.

    Args:
        M: Joint-space inertia ``(nv, nv)``.
        h: Nonlinear effects ``(nv,)``.
        J_contacts: Stacked contact Jacobians ``(6 k, nv)``.
        rows: Velocity indices ``(m,)``.
        sign: ``±1``.
        out: Written, first ``m`` rows of ``(≥ m, nv + 6 k)``.
        offset: Written, first ``m`` entries.
    """
    nv, m = M.shape[0], J_contacts.shape[0]
    for r in range(rows.shape[0]):
        i = rows[r]
        for j in range(nv):
            out[r, j] = M[i, j]
        for j in range(m):
            out[r, nv + j] = -J_contacts[j, i]
        offset[r] = sign * h[i]


@_jit
def grasp_rows(
    J_contacts: np.ndarray,
    drift: np.ndarray,
    velocity: np.ndarray,
    error: np.ndarray,
    damping: float,
    stiffness: float,
    out: np.ndarray,
    rhs: np.ndarray,
) -> None:
    """No-slip rows ``J_c q̈ = −J̇_c v − K_d J_c v − K_p e`` (:mod:`wbc.formulation`).

    Writes ``J_c`` into the first ``nv`` columns of ``out`` ``(6 k, ≥ nv)``
    (the other columns are left as they are) and the right-hand side into
    ``rhs`` ``(6 k,)``.
    """
    m, nv = J_contacts.shape
    for i in range(m):
        for j in range(nv):
            out[i, j] = J_contacts[i, j]
        rhs[i] = -drift[i] - damping * velocity[i] - stiffness * error[i]


@_jit
def equality_rows(
    M: np.ndarray,
    h: np.ndarray,
    J_contacts: np.ndarray,
    unactuated: np.ndarray,
    drift: np.ndarray,
    velocity: np.ndarray,
    error: np.ndarray,
    damping: float,
    stiffness: float,
    A: np.ndarray,
    b: np.ndarray,
) -> None:
    """The equality rows of :class:`wbc.formulation.Formulation` in one call.

    The unactuated dynamics rows (:func:`dynamics_rows` with ``sign = −1``)
    first, then the no-slip rows (:func:`grasp_rows`) below them, in the
    first ``nv`` columns (the no-slip rows' ``λ`` columns are left as they are).
    """
    m = unactuated.shape[0]
    dynamics_rows(M, h, J_contacts, unactuated, -1.0, A, b)
    grasp_rows(J_contacts, drift, velocity, error, damping, stiffness, A[m:], b[m:])


@_jit
def state_from_mujoco(
    qpos: np.ndarray,
    qvel: np.ndarray,
    joint_qpos_mj: np.ndarray,
    joint_dof_mj: np.ndarray,
    joint_q_pin: np.ndarray,
    joint_v_pin: np.ndarray,
    object_qpos_mj: int,
    object_dof_mj: int,
    object_q_pin: int,
    object_v_pin: int,
    q: np.ndarray,
    v: np.ndarray,
) -> None:
    """Pinocchio ``q``, ``v`` from MuJoCo ``qpos``, ``qvel`` (see :mod:`wbc.conversions`).

    The object's quaternion goes from ``(w, x, y, z)`` to ``(x, y, z, w)`` and
    its linear velocity from the world frame to the body frame
    (``v_pin = Rᵀ v_mj``); its angular velocity is in the body frame in both.
    No object when ``object_qpos_mj < 0``.
    """
    for k in range(joint_qpos_mj.shape[0]):
        q[joint_q_pin[k]] = qpos[joint_qpos_mj[k]]
        v[joint_v_pin[k]] = qvel[joint_dof_mj[k]]
    if object_qpos_mj < 0:
        return
    a, i = object_qpos_mj, object_q_pin
    w, x, y, z = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    for j in range(3):
        q[i + j] = qpos[a + j]
    q[i + 3], q[i + 4], q[i + 5], q[i + 6] = qpos[a + 4], qpos[a + 5], qpos[a + 6], qpos[a + 3]
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    d, i = object_dof_mj, object_v_pin
    for r in range(3):
        v[i + r] = R[0, r] * qvel[d] + R[1, r] * qvel[d + 1] + R[2, r] * qvel[d + 2]
        v[i + 3 + r] = qvel[d + 3 + r]


@_jit
def add_least_squares(
    H: np.ndarray, g: np.ndarray, J: np.ndarray, r: np.ndarray, w: np.ndarray
) -> None:
    """``H[:k, :k] += Jᵀ W J``, ``g[:k] −= Jᵀ W r`` in place (``W = diag(w)``, ``k = J.shape[1]``).

    The cost ``½‖J y − r‖²_W`` of a task on the leading block ``y`` of ``x``
    (:meth:`wbc.task.AccelerationTask.add_to`, ``y = q̈``).
    """
    m, k = J.shape
    for i in range(m):
        wi = w[i]
        for a in range(k):
            wa = wi * J[i, a]
            if wa == 0.0:
                continue
            g[a] -= wa * r[i]
            for b in range(k):
                H[a, b] += wa * J[i, b]


@_jit
def reset_cost(H: np.ndarray, g: np.ndarray, diagonal: float) -> None:
    """``H ← diagonal · I``, ``g ← 0`` in place: the cost before the tasks add theirs."""
    n = H.shape[0]
    for i in range(n):
        for j in range(n):
            H[i, j] = 0.0
        H[i, i] = diagonal
        g[i] = 0.0


@_jit
def add_regularization(
    H: np.ndarray,
    g: np.ndarray,
    nv: int,
    w_acceleration: float,
    w_wrench: float,
    w_torque: float,
    T: np.ndarray,
    t0: np.ndarray,
) -> None:
    """Add ``½ (w_q ‖q̈‖² + w_λ ‖λ‖² + w_τ ‖T x + t₀‖²)`` to the cost, in place.

    ``x = (q̈, λ)`` with ``q̈`` its first ``nv`` entries
    (:class:`wbc.tasks.Regularization`).
    """
    n = H.shape[0]
    for i in range(n):
        H[i, i] += w_acceleration if i < nv else w_wrench
    if w_torque == 0.0:
        return
    for r in range(T.shape[0]):
        for a in range(n):
            wa = w_torque * T[r, a]
            if wa == 0.0:
                continue
            g[a] += wa * t0[r]
            for b in range(n):
                H[a, b] += wa * T[r, b]


# ------------------------------------------------------------- SE(3) algebra


@_jit
def _skew_square_terms(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[ω]×`` and ``[ω]×²`` ``(3, 3)``."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 2] = -w[2], w[1], -w[0]
    S[1, 0], S[2, 0], S[2, 1] = w[2], -w[1], w[0]
    return S, _mm(S, S)


@_jit
def se3_log(T: np.ndarray, out: np.ndarray) -> None:
    r"""``log6`` of a homogeneous pose into ``out = (v, ω)`` ``(6,)`` (``pin.log6``).

    ``ω = log3(R)`` and ``v = V(ω)⁻¹ p`` with
    ``V⁻¹ = I − ½[ω]× + α [ω]×²``, ``α = (1 − θ sin θ / (2 (1 − cos θ)))/θ²``
    written as ``(1 − (θ/2) cot(θ/2))/θ²``, which has no ``1 − cos θ`` to
    cancel (Pinocchio's form loses ~1e-11 near 1e-3 rad); a Taylor series
    below 1e-3 rad.
    """
    w = np.empty(3)
    log3(T[:3, :3], w)
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    theta = np.sqrt(t2)
    if theta < 1e-3:
        alpha = 1.0 / 12.0 + t2 / 720.0
    else:
        half = 0.5 * theta
        alpha = (1.0 - half * np.cos(half) / np.sin(half)) / t2
    S, S2 = _skew_square_terms(w)
    for r in range(3):
        s = T[r, 3]
        for c in range(3):
            s += (-0.5 * S[r, c] + alpha * S2[r, c]) * T[c, 3]
        out[r] = s
        out[3 + r] = w[r]


@_jit
def se3_exp(xi: np.ndarray, out: np.ndarray) -> None:
    r"""``exp6`` of a twist ``ξ = (v, ω)`` ``(6,)`` into a homogeneous pose ``out`` ``(4, 4)``.

    ``R = I + (sin θ/θ)[ω]× + ((1 − cos θ)/θ²)[ω]×²`` and ``p = V v``,
    ``V = I + ((1 − cos θ)/θ²)[ω]× + ((θ − sin θ)/θ³)[ω]×²`` (``pin.exp6``;
    Taylor series below 1e-3 rad).
    """
    w = xi[3:]
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    theta = np.sqrt(t2)
    if theta < 1e-3:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
        c = 1.0 / 6.0 - t2 / 120.0
    else:
        a = np.sin(theta) / theta
        s = np.sin(0.5 * theta)
        b = 2.0 * s * s / t2  # (1 − cos θ)/θ², without the cancellation
        c = (theta - np.sin(theta)) / (t2 * theta)
    S, S2 = _skew_square_terms(w)
    for r in range(3):
        p = xi[r]
        for col in range(3):
            eye = 1.0 if r == col else 0.0
            out[r, col] = eye + a * S[r, col] + b * S2[r, col]
            p += (b * S[r, col] + c * S2[r, col]) * xi[col]
        out[r, 3] = p
        out[3, r] = 0.0
    out[3, 3] = 1.0


@_jit
def se3_interpolate(T0: np.ndarray, T1: np.ndarray, fraction: float, out: np.ndarray) -> None:
    """``T0 · exp6(f · log6(T0⁻¹ T1))`` into ``out`` ``(4, 4)``: a share ``f`` of the way."""
    rel = np.empty((4, 4))  # T0⁻¹ T1
    for r in range(3):
        for col in range(3):
            rel[r, col] = T0[0, r] * T1[0, col] + T0[1, r] * T1[1, col] + T0[2, r] * T1[2, col]
        d = 0.0
        for k in range(3):
            d += T0[k, r] * (T1[k, 3] - T0[k, 3])
        rel[r, 3] = d
    xi = np.empty(6)
    se3_log(rel, xi)
    for k in range(6):
        xi[k] *= fraction
    step = np.empty((4, 4))
    se3_exp(xi, step)
    _copy_matrix(_mm(T0, step), out)


@_jit
def _is_approx(a: np.ndarray, b: np.ndarray, prec: float) -> bool:
    """Eigen's ``isApprox``: ``‖a − b‖ ≤ prec · min(‖a‖, ‖b‖)`` (Frobenius)."""
    d = na = nb = 0.0
    for x in range(a.shape[0]):
        for y in range(a.shape[1]):
            d += (a[x, y] - b[x, y]) ** 2
            na += a[x, y] ** 2
            nb += b[x, y] ** 2
    return np.sqrt(d) <= prec * np.sqrt(min(na, nb))


@_jit
def se3_is_approx(T0: np.ndarray, T1: np.ndarray, prec: float) -> bool:
    """``pin.SE3.isApprox`` of two homogeneous poses: rotations and translations apart."""
    return _is_approx(T0[:3, :3], T1[:3, :3], prec) and _is_approx(T0[:3, 3:], T1[:3, 3:], prec)


# ------------------------------------------------------------- energy tank


@_jit
def gate_energy(books: np.ndarray, energy: float) -> float:
    """Share ``∈ [0, 1]`` of a spring-energy increase the tank pays (:class:`wbc.tank.EnergyGate`).

    ``books = (T, T_min, δ, granted)``: the tank level, its floor, the
    zero-order-hold margin and what was already granted this tick (updated).
    """
    if energy <= 0.0:
        return 1.0
    available = books[0] - books[3] - books[1] - 2.0 * books[2]
    fraction = min(max(available / energy, 0.0), 1.0)
    books[3] += fraction * energy
    return fraction


@_jit
def quadratic_form(K: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """``aᵀ K b`` (a spring's energy and power)."""
    s = 0.0
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            s += a[i] * K[i, j] * b[j]
    return s


@_jit
def spring_energy(T: np.ndarray, T_target: np.ndarray, K: np.ndarray) -> float:
    """``½ eᵀ K e`` of the pose error ``e`` of ``T`` to ``T_target`` (:func:`pose_error`)."""
    e = np.empty(6)
    pose_error(T, T_target, e)
    return 0.5 * quadratic_form(K, e, e)


@_jit
def torque_rows(
    limits: np.ndarray,
    scale: float,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """The rows ``−τ_max − t₀ ≤ T x ≤ τ_max − t₀`` with ``τ_max = scale · limits``
    (:class:`wbc.constraints.TorqueLimits`): ``T`` into ``C``, the bounds into
    ``lower``, ``upper``."""
    for i in range(limits.shape[0]):
        bound = scale * limits[i]
        lower[i] = -bound - tau_offset[i]
        upper[i] = bound - tau_offset[i]
        for j in range(C.shape[1]):
            C[i, j] = tau_matrix[i, j]


@_jit
def book_energy(books: np.ndarray, delta: float, maximum: float) -> float:
    """Add ``delta`` [J] to the tank level ``books[0]``, capped at ``maximum``;
    returns the energy spilled at the cap (:class:`wbc.constraints.EnergyTank`)."""
    level = books[0] + delta
    spilled = 0.0
    if level > maximum:
        spilled = level - maximum
        level = maximum
    books[0] = level
    return spilled


@_jit
def tank_tick(
    books: np.ndarray,
    booked: np.ndarray,
    V: float,
    P: float,
    maximum: float,
    dt: float,
    v: np.ndarray,
    g: np.ndarray,
    v_index: np.ndarray,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> float:
    """One tick of :class:`wbc.constraints.EnergyTank`.

    ``V`` [J] and ``P`` [W] are the springs' energy and power at this tick.
    Books ``delta``, the
    spring energy ``booked[0]`` at the last booking less ``V`` (which then
    becomes ``booked[0]``), capped at ``maximum`` (:func:`book_energy`),
    starts the gate's tick (nothing granted) and writes the tank row
    (:func:`tank_row`) for the budget ``max(T − T_min − δ, 0) / dt`` less
    ``P`` into ``C`` ``(1, n)``, ``lower`` and ``upper`` ``(1,)``
    (``lower = −inf``). Returns the energy spilled at the cap.
    """
    delta = booked[0] - V
    booked[0] = V
    spilled = book_energy(books, delta, maximum)
    books[3] = 0.0
    budget = max(books[0] - books[1] - books[2], 0.0) / dt
    lower[0] = -np.inf
    upper[0] = tank_row(v, g, v_index, tau_matrix, tau_offset, budget - P, C[0])
    return spilled


@_jit
def tank_work(tau: np.ndarray, q: np.ndarray, q_before: np.ndarray, q_index: np.ndarray) -> float:
    """``τᵀ (q_a − q_a,before)``: the work of torques held over a step [J].

    ``q_a = q[q_index]``, the actuated positions in actuator order, as ``tau``.
    """
    work = 0.0
    for k in range(q_index.shape[0]):
        i = q_index[k]
        work += tau[k] * (q[i] - q_before[i])
    return work


@_jit
def tank_step(
    tau: np.ndarray,
    q: np.ndarray,
    q_before: np.ndarray,
    q_index: np.ndarray,
    potential_change: float,
    spring_energy: float,
    spring_energy_before: float,
    books: np.ndarray,
    maximum: float,
) -> float:
    """Book the step just taken into the tank level ``books[0]``
    (:meth:`wbc.constraints.EnergyTank.after_step`): ``ΔT = −(W − ΔU + ΔV)`` with
    ``W`` = :func:`tank_work`, ``ΔU`` = ``potential_change`` and
    ``ΔV = spring_energy − spring_energy_before``, capped at ``maximum``
    (:func:`book_energy`); returns the energy spilled at the cap.
    """
    work = tank_work(tau, q, q_before, q_index) - potential_change
    return book_energy(books, -(work + spring_energy - spring_energy_before), maximum)


@_jit
def affine(A: np.ndarray, x: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """``A x + c`` into ``out`` ``(n,)``, each row of ``A x`` summed in column order
    (``c`` may be ``out`` itself)."""
    n, k = A.shape
    for i in range(n):
        s = 0.0
        for p in range(k):
            s += A[i, p] * x[p]
        out[i] = s + c[i]


@_jit
def tank_row(
    v: np.ndarray,
    g: np.ndarray,
    v_index: np.ndarray,
    tau_matrix: np.ndarray,
    tau_offset: np.ndarray,
    free: float,
    row: np.ndarray,
) -> float:
    r"""The row ``v_aᵀ T_x x ≤ vᵀ g + free − v_aᵀ t₀`` of :class:`wbc.constraints.EnergyTank`.

    ``τ = T_x x + t₀`` is the torque map and ``free`` the power the tank may
    spend this tick beyond gravity compensation, ``budget − V̇``. Writes
    ``v_aᵀ T_x`` into ``row`` ``(n,)`` and returns the right-hand side.
    """
    rhs = free
    for i in range(v.shape[0]):
        rhs += v[i] * g[i]
    for j in range(row.shape[0]):
        row[j] = 0.0
    for k in range(v_index.shape[0]):
        vk = v[v_index[k]]
        rhs -= vk * tau_offset[k]
        for j in range(row.shape[0]):
            row[j] += vk * tau_matrix[k, j]
    return rhs


# ------------------------------------------------------------- tasks


@_jit
def object_impedance(
    T_object: np.ndarray,
    v_object: np.ndarray,
    J_object: np.ndarray,
    Lambda: np.ndarray,
    target: np.ndarray,
    requested: np.ndarray,
    target_velocity: np.ndarray,
    target_acceleration: np.ndarray,
    K: np.ndarray,
    K_target: np.ndarray,
    stiffness_step: float,
    zeta: float,
    weights: np.ndarray,
    books: np.ndarray,
    gated: bool,
    H: np.ndarray,
    g: np.ndarray,
    e: np.ndarray,
    D: np.ndarray,
    basis: np.ndarray,
    r: np.ndarray,
    terms: np.ndarray,
) -> None:
    r"""One tick of :class:`wbc.tasks.ObjectImpedance`, its cost added to ``H``, ``g``.

    In order: move ``target`` toward ``requested`` as far as the tank pays
    (``gated``; the granted share is the reference rate), move ``K`` toward
    ``K_target`` by at most ``stiffness_step`` per entry, gated the same way
    (if ``terms[1]`` is 0: ``K`` had not reached ``K_target``, or a new one was
    asked for), then the pose error ``e``, the damping ``D`` of ratio ``ζ``
    (:func:`impedance_terms`) and ``½‖J_o q̈ + J̇_o v − ν̇_des‖²_W`` with
    ``ν̇_des = r a_d − Λ⁻¹(K e + D ė)``, ``ė = ν − r ν_d``. ``target``, ``K``,
    ``books``, ``H``, ``g``, ``e`` and ``D`` are updated in place, and
    ``basis``, the eigenvectors of the damping design, warm-starts it
    (:func:`impedance_terms`).

    ``ν̇_des − J̇_o v`` is written into ``r`` ``(6,)``, and into ``terms``
    ``(4,)``: the reference rate, whether ``K`` has reached ``K_target``
    (1 or 0), the spring energy ``½ eᵀKe`` and the spring power ``eᵀKė``,
    with the ``K``, ``e`` and ``ė`` of the tick (the energy tank's kernel
    reads the last two, :func:`tank_tick`).
    """
    rate = 1.0
    pose_error(T_object, target, e)
    if gated and not se3_is_approx(requested, target, 1e-12):
        e_new = np.empty(6)
        pose_error(T_object, requested, e_new)
        rate = gate_energy(books, 0.5 * (quadratic_form(K, e_new, e_new) - quadratic_form(K, e, e)))
        if rate == 1.0:  # the whole step is paid for
            _copy_matrix(requested, target)
            _copy_vector(e_new, e)
        else:
            se3_interpolate(target.copy(), requested, rate, target)
            pose_error(T_object, target, e)
    ramp = terms[1] == 0.0  # K had not reached K_target at the last tick, or it changed
    reached = not ramp
    if ramp:
        reached = True
        for i in range(6):
            for j in range(6):
                if K[i, j] != K_target[i, j]:
                    reached = False
        if not reached:
            dK = np.empty((6, 6))
            for i in range(6):
                for j in range(6):
                    dK[i, j] = min(max(K_target[i, j] - K[i, j], -stiffness_step), stiffness_step)
            if gated:
                dK *= gate_energy(books, 0.5 * quadratic_form(dK, e, e))
            K_new = K + dK
            for i in range(6):
                for j in range(6):
                    K[i, j] = 0.5 * (K_new[i, j] + K_new[j, i])
    e_dot = v_object - rate * target_velocity
    D_new, acceleration = impedance_terms(K, Lambda, zeta, e, e_dot, basis)
    _copy_matrix(D_new, D)
    vx, vy, vz = v_object[0], v_object[1], v_object[2]
    wx, wy, wz = v_object[3], v_object[4], v_object[5]
    for i in range(6):
        r[i] = rate * target_acceleration[i] - acceleration[i]
    r[0] -= wy * vz - wz * vy  # − J̇_o v = −(ω × ṗ, 0)
    r[1] -= wz * vx - wx * vz
    r[2] -= wx * vy - wy * vx
    add_least_squares(H, g, J_object, r, weights)
    terms[0] = rate
    terms[1] = 1.0 if reached else 0.0
    terms[2] = 0.5 * quadratic_form(K, e, e)
    terms[3] = quadratic_form(K, e, e_dot)


@_jit
def pad_pose(
    T_pads: np.ndarray,
    J_pads: np.ndarray,
    v_pads: np.ndarray,
    a_pads: np.ndarray,
    k: int,
    target: np.ndarray,
    target_velocity: np.ndarray,
    target_acceleration: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    w: np.ndarray,
    J: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
) -> None:
    r"""``½ ‖J q̈ + J̇v − a_des‖²_W`` of :class:`wbc.tasks.PadPose` added to ``H``, ``g``.

    Pad ``k``'s world-aligned Jacobian ``J = diag(R, R) J_local`` is written
    into ``J`` ``(6, nv)``, its drift is ``(R (a_v + ω × v), R a_ω)``
    (:class:`wbc.state.PadKinematics`), and ``a_des = a_d − K e − D ė`` with
    ``e`` :func:`pose_error` to ``target`` and ``ė = (R v, R ω) − ν_d``;
    ``stiffness``, ``damping`` and the row weights ``w`` are ``(6,)``.
    """
    T, Jl, v, a = T_pads[k], J_pads[k], v_pads[k], a_pads[k]
    nv = Jl.shape[1]
    for r in range(3):
        for c in range(nv):
            J[r, c] = T[r, 0] * Jl[0, c] + T[r, 1] * Jl[1, c] + T[r, 2] * Jl[2, c]
            J[3 + r, c] = T[r, 0] * Jl[3, c] + T[r, 1] * Jl[4, c] + T[r, 2] * Jl[5, c]
    # ω × v (LOCAL), for the classical acceleration of the site
    cx = v[4] * v[2] - v[5] * v[1]
    cy = v[5] * v[0] - v[3] * v[2]
    cz = v[3] * v[1] - v[4] * v[0]
    local = np.empty(12)  # LOCAL twist and drift, then rotated
    local[0], local[1], local[2] = v[0], v[1], v[2]
    local[3], local[4], local[5] = v[3], v[4], v[5]
    local[6], local[7], local[8] = a[0] + cx, a[1] + cy, a[2] + cz
    local[9], local[10], local[11] = a[3], a[4], a[5]
    world = np.empty(12)
    for block in range(4):
        o = 3 * block
        for r in range(3):
            world[o + r] = T[r, 0] * local[o] + T[r, 1] * local[o + 1] + T[r, 2] * local[o + 2]
    e = np.empty(6)
    pose_error(T, target, e)
    residual = np.empty(6)  # a_des − J̇v
    for i in range(6):
        rate = world[i] - target_velocity[i]
        spring = stiffness[i] * e[i] + damping[i] * rate
        residual[i] = target_acceleration[i] - spring - world[6 + i]
    add_least_squares(H, g, J, residual, w)


@_jit
def posture(
    J: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    q_index: np.ndarray,
    v_index: np.ndarray,
    target: np.ndarray,
    stiffness: np.ndarray,
    zeta: float,
    weight: float,
    H: np.ndarray,
    g: np.ndarray,
) -> bool:
    r"""``½ w ‖N (q̈ − q̈_des)‖²`` of :class:`wbc.tasks.Posture` added to ``H``, ``g``.

    ``N = I − Jᵀ(JJᵀ)⁻¹J`` (:func:`null_space_projector`) is symmetric and
    idempotent, so the cost adds ``w N`` to ``H`` and ``−w N q̈_des`` to ``g``;
    ``q̈_des`` is ``−K (q − q₀) − 2ζ√K q̇`` on the actuated velocities
    ``v_index`` (positions ``q_index``), zero elsewhere.

    Returns:
        False (with ``H``, ``g`` untouched) if ``J`` has lost row rank, else True.
    """
    nv = v.shape[0]
    if J.shape[0] == 0:
        N = np.eye(nv)
    else:
        N = np.zeros((nv, nv))
        if not _null_space_projector_into(J, N):
            return False
    qdd = np.zeros(nv)
    for k in range(v_index.shape[0]):
        kk = stiffness[k]
        i = v_index[k]
        qdd[i] = -kk * (q[q_index[k]] - target[k]) - 2.0 * zeta * np.sqrt(kk) * v[i]
    for a in range(nv):
        s = 0.0
        for b in range(nv):
            H[a, b] += weight * N[a, b]
            s += N[a, b] * qdd[b]
        g[a] -= weight * s
    return True


@_jit
def add_block(
    H: np.ndarray,
    g: np.ndarray,
    start: int,
    H_block: np.ndarray,
    weight: float,
    setpoint: np.ndarray,
    scale: float,
    g_block: np.ndarray,
) -> None:
    """``H[s:s+m, s:s+m] += H_block``, ``g[s:s+m] −= c · g_block`` in place
    (``s = start``, ``c = weight · setpoint[0] · scale``)."""
    scale = weight * setpoint[0] * scale
    m = H_block.shape[0]
    for a in range(m):
        g[start + a] -= scale * g_block[a]
        for b in range(m):
            H[start + a, start + b] += H_block[a, b]


@_jit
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

    The measurement of :meth:`wbc.world.MujocoWorld.contact_wrenches`.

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
        o = _mv(R_object, p_oc[k])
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
        R = _mm(R_object, R_oc[k])
        for c in range(3):
            out[k, c] = R[0, c] * world[k, 0] + R[1, c] * world[k, 1] + R[2, c] * world[k, 2]
            out[k, 3 + c] = R[0, c] * world[k, 3] + R[1, c] * world[k, 4] + R[2, c] * world[k, 5]


@_jit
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

    The measurement of :meth:`wbc.world.MujocoWorld.pad_offsets`.

    Args:
        R_object, p_object: World pose of the object body.
        p_oc: Contact frame origins in the object frame ``(k, 3)``.
        site_xmat, site_xpos: ``MjData.site_xmat`` ``(nsite, 9)`` and ``site_xpos``.
        site_ids: The pad site of each contact ``(k,)``.
        out: Written with the offsets ``(k, 3)`` [m].
    """
    for k in range(out.shape[0]):
        s = site_ids[k]
        d = _mv(R_object, p_oc[k]) + p_object - site_xpos[s]
        for c in range(3):  # R_padᵀ d, R_pad row-major in site_xmat
            out[k, c] = (
                site_xmat[s, c] * d[0] + site_xmat[s, 3 + c] * d[1] + site_xmat[s, 6 + c] * d[2]
            )


@_jit
def cone_margins(W: np.ndarray, A: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    r"""Margins ``1 − max_k a_k·w / (c_k f_z)`` of wrenches ``W`` ``(N, 6)``.

    The arithmetic of :class:`wbc.wrench_cone.ConeMargins`.

    ``A`` is the cone matrix with its ``f_z`` column zeroed, ``c = −U[:, f_z]``;
    ``out`` ``(N,)`` gets ``-inf`` where ``f_z ≤ 0``.
    """
    for i in range(W.shape[0]):
        fz = W[i, 2]
        if not fz > 0.0:
            out[i] = -np.inf
            continue
        worst = -np.inf
        for k in range(A.shape[0]):
            s = 0.0
            for j in range(6):
                s += A[k, j] * W[i, j]
            worst = max(worst, s / (fz * c[k]))
        out[i] = 1.0 - worst


@_jit
def largest_ratio(values: np.ndarray, limit: np.ndarray) -> float:
    """``max_i |values_i| / limit_i`` (``-inf`` when empty): a torque's use of its limits."""
    largest = -np.inf
    for i in range(values.shape[0]):
        largest = max(largest, abs(values[i]) / limit[i])
    return largest


@_jit
def clip_torques(tau: np.ndarray, limit: np.ndarray, out: np.ndarray) -> tuple[bool, float]:
    """Clip ``tau`` to ``±limit`` into ``out``; whether ``tau`` is finite, and its excess.

    Returns:
        ``(finite, excess)`` with ``excess = max_i (|τ_i| − τ_max,i)`` (negative
        when every torque is within its limit); ``out`` is only meaningful
        when ``finite``.
    """
    excess = -np.inf
    for i in range(tau.shape[0]):
        t = tau[i]
        if not np.isfinite(t):
            return False, np.nan
        excess = max(excess, abs(t) - limit[i])
        out[i] = min(max(t, -limit[i]), limit[i])
    return True, excess


_warm = False


def warm_up() -> None:
    """Load (or compile) every kernel here for the argument types of the control cycle.

    Numba loads a kernel's machine code at its first call with a new argument
    type, tens of ms each; :class:`wbc.state.State`,
    :class:`wbc.controller.QPController` and :class:`wbc.world.MujocoWorld`
    (for its measurements) call this at construction so that no control cycle
    pays it. The dummy arguments have the layouts of the hot
    path (C-ordered float64, Pinocchio's Fortran-ordered ``M``, the read-only
    ``State.v``, int64 index arrays). Later calls return at once.
    """
    global _warm
    if _warm:
        return
    # only kernels the cycle calls from Python: a kernel called from another
    # (impedance_terms, symmetric_eigen, contact_terms, se3_interpolate, ...)
    # is compiled into its caller
    z1, z2, e = np.zeros(6), np.zeros((6, 6)), np.eye(6)
    frozen = np.zeros(6)
    frozen.flags.writeable = False
    index = np.arange(6, dtype=np.int64)
    all_finite(z1, z1)
    finite(z1)
    closed_chain_inertia(e, e, e.copy())
    null_space_projector(e[:3].copy())
    dynamics_rows(e, z1, z2, index, 1.0, np.zeros((6, 12)), z1.copy())  # n = nv + 6
    equality_rows(e, z1, z2, index, z1, z1, z1, 1.0, 1.0, np.zeros((12, 12)), np.zeros(12))
    add_least_squares(z2.copy(), z1.copy(), e, z1, z1)
    clip_torques(z1, z1, z1.copy())
    largest_ratio(z1, z1 + 1.0)
    pose_error(np.eye(4), np.eye(4), z1.copy())
    add_regularization(z2.copy(), z1.copy(), 3, 1.0, 1.0, 1.0, e, z1)
    reset_cost(z2.copy(), z1.copy(), 1.0)
    books = np.array([1.0, 0.0, 0.0, 0.0])
    gate_energy(books, 0.5)
    quadratic_form(e, z1, z1)
    spring_energy(np.eye(4), np.eye(4), e)
    tank_step(z1, frozen, frozen, index, 0.0, 0.0, 0.0, books.copy(), 1.0)
    book_energy(books.copy(), 0.0, 1.0)
    torque_rows(z1, 1.0, np.zeros((6, 12)), z1, np.zeros((6, 12)), z1.copy(), z1.copy())
    affine(z2, z1, z1, z1.copy())
    T = np.eye(4)
    H, g = np.zeros((12, 12)), np.zeros(12)
    terms = np.zeros(4)
    object_impedance(
        T, z1, np.zeros((6, 12)), e, T.copy(), T.copy(), z1, z1, e.copy(), e.copy(),
        1.0, 1.0, z1 + 1.0, books, True, H, g, z1.copy(), e.copy(), e.copy(), z1.copy(), terms,
    )  # fmt: skip
    tank_tick(books.copy(), np.zeros(1), 0.0, 0.0, 1.0, 1.0, frozen, z1, index[:3],
                      np.zeros((3, 12)), z1[:3], np.zeros((1, 12)), z1[:1].copy(),
                      z1[:1].copy())  # fmt: skip
    posture(e[:3].copy(), frozen, frozen, index[:3], index[:3], z1[:3], z1[:3], 1.0, 1.0, H, g)
    add_block(z2.copy(), z1.copy(), 0, e, 1.0, z1[:1], 1.0, z1)
    qpos = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # an object at rest, unit quaternion
    state_from_mujoco(
        qpos,
        z1,
        index[:0],
        index[:0],
        index[:0],
        index[:0],
        0,
        0,
        0,
        0,
        np.zeros(7),
        z1.copy(),
    )
    # the measurements of MujocoWorld; MjData.contact's fields are strided
    # views of one record array (layout "A")
    ints, reals = np.zeros((2, 4), dtype=np.int32), np.zeros((2, 20))
    measured_contact_wrenches(
        ints[:, :2], ints[:, 2], ints[:, 3], reals[:, :5], reals[:, 5:14], reals[:, 14:17],
        z1, False, np.full(1, -1, dtype=np.int64), np.zeros(1, dtype=np.bool_), np.eye(3),
        z1[:3], np.eye(3)[None].copy(), np.zeros((1, 3)), np.zeros((1, 6)),
    )  # fmt: skip
    cone_margins(np.zeros((1, 6)), z2, z1, z1.copy())
    pad_offsets(np.eye(3), z1[:3], np.zeros((1, 3)), np.zeros((1, 9)), np.zeros((1, 3)),
                np.zeros(1, dtype=np.int64), np.zeros((1, 3)))  # fmt: skip
    _warm = True
