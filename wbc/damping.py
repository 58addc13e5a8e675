r"""Damping matrices for a matrix stiffness and inertia (seed 003, "Damping design").

For the linearised error dynamics

.. math::

    \Lambda \ddot e + D \dot e + K e = 0

with a symmetric positive definite inertia ``Λ`` and a symmetric stiffness
``K``, :func:`damping_from_ratio` chooses ``D`` by double diagonalisation so
that every mode has the requested damping ratio. The closed form
:func:`damping_from_ratio_sqrt` is kept for comparison: it is exact only when
``Λ K = K Λ``.
"""

from __future__ import annotations

import numpy as np

from .exceptions import ConfigurationError
from .linalg import cho_factor, sym_eig, tri_solve

_SYMMETRY_RTOL = 1e-9
"""Relative tolerance ``‖A − Aᵀ‖_max ≤ rtol · max(1, ‖A‖_max)`` of the symmetry checks."""

_PSD_RTOL = 1e-10
"""Eigenvalues of ``K`` (relative to the largest) above ``-rtol`` count as zero, not negative."""


def _check_symmetric(name: str, A: np.ndarray, n: int | None = None) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ConfigurationError(f"{name} must be a non-empty square matrix, got shape {A.shape}")
    if n is not None and A.shape != (n, n):
        raise ConfigurationError(f"{name} must have shape {(n, n)}, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ConfigurationError(f"{name} must be finite, got {name}={A}")
    asym = float(np.max(np.abs(A - A.T)))
    if asym > _SYMMETRY_RTOL * max(1.0, float(np.max(np.abs(A)))):
        raise ConfigurationError(f"{name} must be symmetric, max |{name} - {name}^T| = {asym:.3g}")
    return 0.5 * (A + A.T)


def _check_spd(name: str, A: np.ndarray) -> None:
    lam_min = float(np.linalg.eigvalsh(A)[0])
    if lam_min <= 0.0:
        raise ConfigurationError(
            f"{name} must be positive definite, smallest eigenvalue of {name} = {lam_min:.3g}"
        )


def _check_zeta(zeta: float | np.ndarray, n: int) -> np.ndarray:
    z = np.asarray(zeta, dtype=float)
    if z.ndim == 0:
        z = np.full(n, float(z))
    if z.shape != (n,):
        raise ConfigurationError(f"zeta must be a scalar or have shape ({n},), got shape {z.shape}")
    if not np.all(np.isfinite(z)) or np.any(z < 0.0):
        raise ConfigurationError(f"zeta must be finite and >= 0, got zeta={z}")
    return z


def _modes(K: np.ndarray, Lambda: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated modes: natural frequencies ``ω`` (ascending) and ``V`` with ``Vᵀ Λ V = I``."""
    Lambda = _check_symmetric("Lambda", Lambda)
    K = _check_symmetric("K", K, Lambda.shape[0])
    _check_spd("Lambda", Lambda)
    import scipy.linalg  # here: a quarter second that importing wbc need not pay

    omega2, V = scipy.linalg.eigh(K, Lambda)
    scale = max(float(np.max(np.abs(omega2))), np.finfo(float).tiny)
    if omega2[0] < -_PSD_RTOL * scale:
        raise ConfigurationError(
            "K must be positive semi-definite, smallest eigenvalue of K v = w^2 Lambda v "
            f"is {omega2[0]:.3g}"
        )
    # eigh's eigenvalues carry an absolute error of about n·eps·scale, whose
    # square root would give a mode of zero stiffness a spurious frequency:
    # values within the semi-definiteness tolerance of zero are zero
    omega2 = np.where(omega2 <= _PSD_RTOL * scale, 0.0, omega2)
    return np.sqrt(omega2), V


def modal_frequencies(K: np.ndarray, Lambda: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Natural frequencies and mass-normalised mode shapes of ``Λ ë + K e = 0``.

    Solves the generalised eigenproblem

    .. math::

        K v_i = \omega_i^2 \Lambda v_i, \qquad V^T \Lambda V = I, \qquad
        V^T K V = \operatorname{diag}(\omega_i^2).

    Args:
        K: Stiffness, symmetric positive semi-definite, shape ``(n, n)`` [N/m or N·m/rad].
        Lambda: Inertia, symmetric positive definite, shape ``(n, n)`` [kg or kg·m²].

    Returns:
        ``(omega, V)``: frequencies in ascending order, shape ``(n,)`` [rad/s],
        and mode shapes as columns, shape ``(n, n)``.

    Raises:
        ConfigurationError: If a matrix is not square, finite and symmetric,
            the shapes differ, ``Lambda`` is not positive definite or ``K`` is
            indefinite.
    """
    return _modes(K, Lambda)


def damping_from_ratio(K: np.ndarray, Lambda: np.ndarray, zeta: float | np.ndarray) -> np.ndarray:
    r"""Damping matrix with modal damping ratios ``ζ`` (double diagonalisation).

    With the modes of :func:`modal_frequencies` (``Vᵀ Λ V = I``,
    ``Vᵀ K V = diag(ω²)``),

    .. math::

        D = V^{-T} \operatorname{diag}(2 \zeta_i \omega_i) V^{-1}
          = \Lambda V \operatorname{diag}(2 \zeta_i \omega_i) V^T \Lambda,

    so that in modal coordinates ``η = V⁻¹ e`` the dynamics decouple into
    ``η̈_i + 2 ζ_i ω_i η̇_i + ω_i² η_i = 0``. The second form (``V⁻¹ = Vᵀ Λ``)
    avoids inverting ``V``. Seed 003, "Double diagonalization damping design";
    Albu-Schäffer et al., ICRA 2003.

    ``K`` may be only positive semi-definite: modes with ``ω_i = 0`` (no
    stiffness, e.g. an unconstrained direction) get zero damping and ``D`` is
    then positive semi-definite. Add damping in those directions separately
    if you want it. With ``K`` and ``ζ > 0`` positive definite, ``D`` is
    symmetric positive definite.

    Args:
        K: Stiffness, symmetric positive semi-definite, shape ``(n, n)`` [N/m or N·m/rad].
        Lambda: Inertia, symmetric positive definite, shape ``(n, n)`` [kg or kg·m²].
        zeta: Damping ratio ``≥ 0`` [-], a scalar or one per mode, shape
            ``(n,)``, in the order of ascending ``ω``.

    Returns:
        ``D``, symmetric, shape ``(n, n)`` [N·s/m or N·m·s/rad].

    Raises:
        ConfigurationError: If a matrix is not square, finite and symmetric,
            the shapes differ, ``Lambda`` is not positive definite, ``K`` is
            indefinite, or ``zeta`` is negative or has the wrong shape.
    """
    omega, V = _modes(K, Lambda)
    z = _check_zeta(zeta, omega.size)
    Lambda = 0.5 * (np.asarray(Lambda, float) + np.asarray(Lambda, float).T)
    LV = Lambda @ V  # = V^{-T}
    D = (LV * (2.0 * z * omega)) @ LV.T
    return 0.5 * (D + D.T)


def damping_from_ratio_fast(K: np.ndarray, Lambda: np.ndarray, zeta: float) -> np.ndarray:
    r""":func:`damping_from_ratio` for a scalar ``ζ``, without input checks (control loop).

    With ``Λ = L Lᵀ`` (Cholesky) and ``L⁻¹ K L⁻ᵀ = W diag(ω²) Wᵀ``, the modes
    are ``V = L⁻ᵀ W`` and

    .. math::

        D = \Lambda V \operatorname{diag}(2\zeta\omega) V^T \Lambda
          = 2 \zeta\, L W \operatorname{diag}(\omega) W^T L^T .

    ``K`` must be symmetric positive semi-definite and ``Λ`` symmetric
    positive definite; the caller guarantees it (a non-SPD ``Λ`` raises
    :class:`numpy.linalg.LinAlgError`). About 15 µs for 6×6 instead of ~60 µs.
    """
    L = cho_factor(Lambda)
    Li_K = tri_solve(L, K)
    K_tilde = tri_solve(L, Li_K.T)
    omega2, W = sym_eig(0.5 * (K_tilde + K_tilde.T))
    LW = L @ W
    D = (LW * (2.0 * zeta * np.sqrt(np.clip(omega2, 0.0, None)))) @ LW.T
    return 0.5 * (D + D.T)


def modal_damping_ratios(K: np.ndarray, D: np.ndarray, Lambda: np.ndarray) -> np.ndarray:
    r"""Damping ratio of each undamped mode for a given damping matrix.

    .. math::

        \zeta_i = \frac{(V^T D V)_{ii}}{2 \omega_i}

    with the modes of :func:`modal_frequencies`. This is the exact damping
    ratio of mode ``i`` when ``Vᵀ D V`` is diagonal (as for
    :func:`damping_from_ratio`); otherwise ``D`` couples the modes and the
    value is only the diagonal ("proportional") part.

    Args:
        K: Stiffness, symmetric positive semi-definite, shape ``(n, n)``.
        D: Damping, symmetric, shape ``(n, n)``.
        Lambda: Inertia, symmetric positive definite, shape ``(n, n)``.

    Returns:
        ``ζ``, shape ``(n,)``, in the order of ascending ``ω``; ``nan`` for
        zero-frequency modes.

    Raises:
        ConfigurationError: If a matrix is invalid (see :func:`damping_from_ratio`).
    """
    omega, V = _modes(K, Lambda)
    D = _check_symmetric("D", D, omega.size)
    d = np.einsum("ij,ik,kj->j", V, D, V)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(omega > 0.0, d / (2.0 * np.where(omega > 0.0, omega, 1.0)), np.nan)


def _sqrtm_psd(name: str, A: np.ndarray) -> np.ndarray:
    lam, Q = np.linalg.eigh(A)
    if lam[0] < -_PSD_RTOL * max(float(np.max(np.abs(lam))), np.finfo(float).tiny):
        raise ConfigurationError(
            f"{name} must be positive semi-definite, smallest eigenvalue of {name} = {lam[0]:.3g}"
        )
    S = (Q * np.sqrt(np.clip(lam, 0.0, None))) @ Q.T
    return 0.5 * (S + S.T)


def damping_from_ratio_sqrt(K: np.ndarray, Lambda: np.ndarray, zeta: float) -> np.ndarray:
    r"""Closed-form damping from matrix square roots (seed 003), for comparison.

    .. math::

        D = \zeta \left(\Lambda^{1/2} K^{1/2} + K^{1/2} \Lambda^{1/2}\right)

    This gives every mode the ratio ``ζ`` only when ``Λ K = K Λ`` (then both
    square roots share the eigenvectors and ``D`` equals
    :func:`damping_from_ratio`). Otherwise the modal ratios differ from ``ζ``,
    ``D`` couples the modes, and ``D`` can even be indefinite, so that the
    energy ``½ ėᵀ Λ ė + ½ eᵀ K e`` grows for some states (``Ė = −ėᵀ D ė``),
    which breaks passivity arguments. For ``ζ = 1`` the system still factors
    into two stable first-order systems ``Λ^½ ẇ + K^½ w = 0``,
    ``Λ^½ ė + K^½ e = w`` (seed 003), so it is stable, just not "critically
    damped" mode by mode. Prefer :func:`damping_from_ratio`.

    Args:
        K: Stiffness, symmetric positive semi-definite, shape ``(n, n)``.
        Lambda: Inertia, symmetric positive definite, shape ``(n, n)``.
        zeta: Damping ratio ``ξ ≥ 0`` (a scalar) [-].

    Returns:
        ``D``, symmetric (possibly indefinite), shape ``(n, n)``.

    Raises:
        ConfigurationError: If a matrix is invalid or ``zeta`` is not a
            finite non-negative scalar.
    """
    Lambda = _check_symmetric("Lambda", Lambda)
    K = _check_symmetric("K", K, Lambda.shape[0])
    _check_spd("Lambda", Lambda)
    z = np.asarray(zeta, dtype=float)
    if z.ndim != 0 or not np.isfinite(z) or z < 0.0:
        raise ConfigurationError(f"zeta must be a finite scalar >= 0, got zeta={zeta!r}")
    L_half = _sqrtm_psd("Lambda", Lambda)
    K_half = _sqrtm_psd("K", K)
    P = L_half @ K_half
    return float(z) * (P + P.T)
