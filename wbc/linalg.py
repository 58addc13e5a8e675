"""Small dense linear algebra for the control loop.

NumPy's ``linalg`` wrappers cost about 10 µs a call on these matrix sizes
(6 to 40), most of it Python overhead; the LAPACK routines behind them cost
1 to 5 µs. The hot path uses these thin wrappers, which check the LAPACK
``info`` flag and raise :class:`numpy.linalg.LinAlgError` like NumPy does.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def cho_factor(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor ``L`` of a symmetric positive definite ``A`` (``A = L Lᵀ``)."""
    L, info = lapack.dpotrf(A, lower=1, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (dpotrf info={info})")
    return L


def cho_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A⁻¹ B`` from the lower Cholesky factor of ``A``."""
    X, info = lapack.dpotrs(L, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
    return X


def tri_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``L⁻¹ B`` for a lower-triangular ``L`` (``scipy.linalg.solve_triangular`` costs ~80 µs)."""
    X, info = lapack.dtrtrs(L, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular matrix (dtrtrs info={info})")
    return X


def spd_solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A⁻¹ B`` for a symmetric positive definite ``A``."""
    _, X, info = lapack.dposv(A, B, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (dposv info={info})")
    return X


def spd_inverse(A: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite ``A``."""
    return spd_solve(A, np.eye(A.shape[0]))


def sym_eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric ``A``."""
    w, V, info = lapack.dsyev(A, compute_v=1, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dsyev did not converge (info={info})")
    return w, V


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``numpy.cross`` costs ~15 µs here)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
