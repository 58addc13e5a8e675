"""Small dense linear algebra for the control loop.

Two kinds, for two callers:

* thin LAPACK wrappers for Python code (NumPy's ``linalg`` wrappers cost
  about 10 µs a call on these matrix sizes, 6 to 40, most of it Python
  overhead; the LAPACK routines behind them 1 to 5 µs); they check LAPACK's
  ``info`` flag and raise :class:`numpy.linalg.LinAlgError` like NumPy;
* compiled kernels (:mod:`wbc.jit`) for the other kernels and the hot path:
  products and copies written as loops (Numba would call BLAS, which costs
  more than the arithmetic at these sizes), Cholesky factors and triangular
  solves, a warm-started Jacobi eigen-decomposition of small symmetric
  matrices, the null-space projector ``I − Jᵀ(JJᵀ)⁻¹J``, the least-squares
  accumulation ``H += AᵀWA``, ``g −= AᵀWb`` and finiteness checks.

``tests/test_kernels.py`` checks each kernel against its NumPy definition.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from .jit import kernel, warms


@functools.cache
def _lapack() -> Any:
    """SciPy's LAPACK bindings, imported at the first call (a quarter second that
    ``wbc --help`` and ``wbc list`` need not pay)."""
    from scipy.linalg import lapack

    return lapack


def cho_factor(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor ``L`` of a symmetric positive definite ``A`` (``A = L Lᵀ``)."""
    L, info = _lapack().dpotrf(A, lower=1, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (dpotrf info={info})")
    return L


def cho_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A⁻¹ B`` from the lower Cholesky factor of ``A``."""
    X, info = _lapack().dpotrs(L, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
    return X


def tri_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``L⁻¹ B`` for a lower-triangular ``L`` (``scipy.linalg.solve_triangular`` costs ~80 µs)."""
    X, info = _lapack().dtrtrs(L, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular matrix (dtrtrs info={info})")
    return X


def spd_solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A⁻¹ B`` for a symmetric positive definite ``A``."""
    _, X, info = _lapack().dposv(A, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (dposv info={info})")
    return X


def spd_inverse(A: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite ``A``."""
    return spd_solve(A, np.eye(A.shape[0]))


def sym_eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric ``A``."""
    w, V, info = _lapack().dsyev(A, compute_v=1, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dsyev did not converge (info={info})")
    return w, V


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``numpy.cross`` costs ~15 µs here)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


# ---------------------------------------------------------------- kernels
# Compiled (wbc.jit.kernel): float64 in, no input checks; callers validate.


@kernel
def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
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


@kernel
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` in loops (see :func:`matmul`), each row summed in column order."""
    out = np.zeros(A.shape[0])
    affine(A, x, out, out)
    return out


@kernel
def copy_vector(src: np.ndarray, out: np.ndarray) -> None:
    """``out[:] = src`` for vectors of one length, entry by entry.

    A slice assignment from an array compiles NumPy's shape-mismatch message
    (string formatting: seconds of compile time per kernel); the callers
    guarantee the shapes, so these loops have no check to compile.
    """
    for i in range(src.shape[0]):
        out[i] = src[i]


@kernel
def copy_matrix(src: np.ndarray, out: np.ndarray) -> None:
    """``out[:, :] = src`` for matrices of one shape (see :func:`copy_vector`)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            out[i, j] = src[i, j]


@kernel
def cholesky_into(A: np.ndarray, L: np.ndarray, floor: float) -> bool:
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


@kernel
def cholesky(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of a symmetric positive definite ``A`` (its lower triangle).

    Written out rather than ``np.linalg.cholesky``, whose compiled wrapper
    costs about 1 µs a call on top of LAPACK for these sizes.

    Raises:
        numpy.linalg.LinAlgError: If ``A`` is not positive definite.
    """
    L = np.zeros(A.shape)
    if not cholesky_into(A, L, 0.0):
        raise np.linalg.LinAlgError("matrix is not positive definite")
    return L


@kernel
def gram_cholesky(A: np.ndarray) -> np.ndarray:
    """:func:`cholesky` of a Gram matrix ``A = B Bᵀ``, whose pivots are exactly
    zero only in exact arithmetic when ``B`` loses rank: a pivot at or below
    ``1e-12`` times the largest diagonal entry counts as zero.

    Raises:
        numpy.linalg.LinAlgError: If ``B`` has (numerically) lost rank.
    """
    L = np.zeros(A.shape)
    if not gram_cholesky_into(A, L):
        raise np.linalg.LinAlgError("matrix is not positive definite (rank loss)")
    return L


@kernel
def gram_cholesky_into(A: np.ndarray, L: np.ndarray) -> bool:
    """:func:`gram_cholesky` into the zeroed ``L``; False on a rank loss."""
    scale = 0.0
    for i in range(A.shape[0]):
        scale = max(scale, A[i, i])
    return cholesky_into(A, L, 1e-12 * scale)


@kernel
def forward_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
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


@kernel
def symmetric_eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition ``A = V diag(w) Vᵀ`` of a symmetric ``A`` (``V`` orthonormal).

    Cyclic Jacobi rotations (Golub & Van Loan §8.5), for the small matrices
    of the control cycle (6×6: a few sweeps, about 3 µs, where LAPACK's
    ``dsyevd`` through ``np.linalg.eigh`` costs more). Unsorted; the
    iteration stops when the off-diagonal part is below 1e-15 of ``‖A‖``.
    """
    V = np.eye(A.shape[0])
    return _jacobi(A.copy(), V), V


@kernel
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
    return _jacobi(matmul(matmul(V.T, A), V), V)


@kernel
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


@kernel
def null_space_projector(J: np.ndarray) -> np.ndarray:
    """``N = I − Jᵀ (J Jᵀ)⁻¹ J`` for a ``J`` of full row rank, ``(nv, nv)``.

    Raises:
        numpy.linalg.LinAlgError: If ``J Jᵀ`` is not positive definite (rank loss).
    """
    N = np.zeros((J.shape[1], J.shape[1]))
    if not null_space_projector_into(J, N):
        raise np.linalg.LinAlgError("matrix is not positive definite (rank loss)")
    return N


@kernel
def null_space_projector_into(J: np.ndarray, N: np.ndarray) -> bool:
    """:func:`null_space_projector` into the zero ``N``; False (``N`` untouched)
    if ``J`` has (numerically) lost row rank (:func:`gram_cholesky`'s test)."""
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
    if not gram_cholesky_into(JJt, L):
        return False
    Y = forward_solve(L, J)
    for k in range(m):
        for a in range(nv):
            y = Y[k, a]
            if y != 0.0:
                for b in range(nv):
                    N[a, b] -= y * Y[k, b]
    for a in range(nv):
        N[a, a] += 1.0
    return True


@kernel
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of both vectors is finite (one call for ``q`` and ``v``)."""
    return finite(a) and finite(b)


@kernel
def finite(v: np.ndarray) -> bool:
    """Whether every entry of a vector is finite."""
    for i in range(v.shape[0]):  # noqa: SIM110 - a generator does not compile in nopython mode
        if not np.isfinite(v[i]):
            return False
    return True


@kernel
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


@kernel
def quadratic_form(K: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """``aᵀ K b`` (a spring's energy and power)."""
    s = 0.0
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            s += a[i] * K[i, j] * b[j]
    return s


@kernel
def affine(A: np.ndarray, x: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """``A x + c`` into ``out`` ``(n,)``, each row of ``A x`` summed in column order
    (``c`` may be ``out`` itself)."""
    n, k = A.shape
    for i in range(n):
        s = 0.0
        for p in range(k):
            s += A[i, p] * x[p]
        out[i] = s + c[i]


@kernel
def largest_ratio(values: np.ndarray, limit: np.ndarray) -> float:
    """``max_i |values_i| / limit_i`` (``-inf`` when empty): a torque's use of its limits."""
    largest = -np.inf
    for i in range(values.shape[0]):
        largest = max(largest, abs(values[i]) / limit[i])
    return largest


@warms
def _warm_up() -> None:
    z1, e = np.zeros(6), np.eye(6)
    frozen = z1.copy()
    frozen.setflags(write=False)  # State.q and State.v are read-only
    for a in (z1, frozen):  # and the fallback's scratch state mixes both
        for b in (z1, frozen):
            all_finite(a, b)
    finite(z1)
    null_space_projector(e[:3].copy())
    add_least_squares(np.zeros((6, 6)), z1.copy(), e, z1, z1)
    largest_ratio(z1, z1 + 1.0)
    quadratic_form(e, z1, z1)
    affine(np.zeros((6, 6)), z1, z1, z1.copy())
