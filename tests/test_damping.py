"""Tests of wbc.damping: double diagonalisation against simulation and the sqrt formula."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.stats import special_ortho_group

from wbc.damping import (
    damping_from_ratio,
    damping_from_ratio_sqrt,
    modal_damping_ratios,
    modal_frequencies,
)
from wbc.exceptions import ConfigurationError


def random_spd(rng: np.random.Generator, n: int, lo: float, hi: float) -> np.ndarray:
    Q = special_ortho_group.rvs(n, random_state=rng)
    return Q @ np.diag(rng.uniform(lo, hi, size=n)) @ Q.T


def non_commuting_pair(seed: int = 0, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    K = random_spd(rng, n, 10.0, 400.0)  # [N/m]
    Lambda = random_spd(rng, n, 0.5, 5.0)  # [kg]
    assert np.linalg.norm(K @ Lambda - Lambda @ K) > 1.0
    return K, Lambda


@pytest.mark.parametrize("seed", range(5))
def test_damping_is_spd_with_modal_ratios(seed: int) -> None:
    K, Lambda = non_commuting_pair(seed, n=3 + seed)
    for zeta in (0.3, 1.0, np.linspace(0.1, 0.9, 3 + seed)):
        D = damping_from_ratio(K, Lambda, zeta)
        np.testing.assert_allclose(D, D.T, atol=0.0)
        assert np.linalg.eigvalsh(D)[0] > 0.0
        np.testing.assert_allclose(
            modal_damping_ratios(K, D, Lambda), np.broadcast_to(zeta, (3 + seed,)), rtol=1e-10
        )
        # D is diagonal in the modal coordinates: the modes stay decoupled.
        omega, V = modal_frequencies(K, Lambda)
        np.testing.assert_allclose(V.T @ Lambda @ V, np.eye(3 + seed), atol=1e-12)
        np.testing.assert_allclose(V.T @ K @ V, np.diag(omega**2), atol=1e-9 * omega.max() ** 2)
        DV = V.T @ D @ V
        np.testing.assert_allclose(DV, np.diag(np.diag(DV)), atol=1e-10 * np.abs(DV).max())


def _simulate(
    K: np.ndarray, D: np.ndarray, Lambda: np.ndarray, e0: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """Integrate Λ ë + D ė + K e = 0 from (e0, 0); returns e at times t, shape (len(t), n)."""
    n = e0.size
    A = np.block(
        [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Lambda, K), -np.linalg.solve(Lambda, D)]]
    )
    sol = solve_ivp(
        lambda _, x: A @ x,
        (t[0], t[-1]),
        np.concatenate([e0, np.zeros(n)]),
        method="DOP853",
        t_eval=t,
        rtol=1e-11,
        atol=1e-13,
    )
    assert sol.success
    return sol.y[:n].T


def _extrema(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interior local extrema of a sampled signal, refined by a parabola through 3 samples."""
    i = np.flatnonzero((x[1:-1] - x[:-2]) * (x[2:] - x[1:-1]) < 0) + 1
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    denom = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom
    h = t[1] - t[0]
    return t[i] + shift * h, y1 - 0.25 * (y0 - y2) * shift


@pytest.mark.parametrize("zeta", [0.3, np.array([0.1, 0.3, 0.5])])
def test_simulated_modes_have_the_design_ratio(zeta: float | np.ndarray) -> None:
    K, Lambda = non_commuting_pair(3)
    D = damping_from_ratio(K, Lambda, zeta)
    omega, V = modal_frequencies(K, Lambda)
    zetas = np.broadcast_to(zeta, (3,))
    e0 = V @ np.array([0.01, -0.02, 0.015])  # every mode excited [m]
    t = np.linspace(0.0, 2.2 * 2 * math.pi / (omega[0] * math.sqrt(1 - zetas[0] ** 2)), 40001)
    e = _simulate(K, D, Lambda, e0, t)
    eta = e @ (Lambda @ V)  # modal coordinates: η = V⁻¹ e = Vᵀ Λ e
    for i in range(3):
        z = zetas[i]
        x = eta[:, i] / eta[0, i]
        t_ext, x_ext = _extrema(t, x)
        # First extremum: the overshoot of a released damped oscillator.
        overshoot = math.exp(-math.pi * z / math.sqrt(1 - z**2))
        assert -x_ext[0] == pytest.approx(overshoot, rel=0.02)
        omega_d = omega[i] * math.sqrt(1 - z**2)
        assert t_ext[0] == pytest.approx(math.pi / omega_d, rel=0.02)
        # Logarithmic decrement over one period gives ζ back.
        delta = math.log(x_ext[0] / x_ext[2])
        assert delta / math.sqrt(4 * math.pi**2 + delta**2) == pytest.approx(z, rel=0.02)


def test_commuting_case_both_formulas_agree() -> None:
    rng = np.random.default_rng(7)
    Q = special_ortho_group.rvs(4, random_state=rng)
    K = Q @ np.diag([50.0, 120.0, 300.0, 800.0]) @ Q.T
    Lambda = Q @ np.diag([2.0, 0.7, 1.3, 0.4]) @ Q.T
    assert np.allclose(K @ Lambda, Lambda @ K)
    for zeta in (0.4, 1.0):
        D = damping_from_ratio(K, Lambda, zeta)
        D_sqrt = damping_from_ratio_sqrt(K, Lambda, zeta)
        np.testing.assert_allclose(D_sqrt, D, rtol=1e-10, atol=1e-10)
    # The 1-DoF case is d = 2 ζ sqrt(m k).
    D1 = damping_from_ratio(np.array([[400.0]]), np.array([[2.5]]), 0.7)
    assert D1[0, 0] == pytest.approx(2 * 0.7 * math.sqrt(400.0 * 2.5))


@pytest.mark.parametrize("seed", range(4))
def test_non_commuting_sqrt_formula_misses_the_ratio(seed: int) -> None:
    """Mildly anisotropic pairs: a small miss; SE(3)-like anisotropy: a large one, and D < 0."""
    rng = np.random.default_rng(seed)
    Q1, Q2 = special_ortho_group.rvs(3, size=2, random_state=rng)
    zeta = 0.5
    # Condition numbers 40 and 10: the diagonal ratios are off by a few %.
    K = Q1 @ np.diag([10.0, 63.0, 400.0]) @ Q1.T
    Lambda = Q2 @ np.diag([0.5, 1.6, 5.0]) @ Q2.T
    D_sqrt = damping_from_ratio_sqrt(K, Lambda, zeta)
    ratios = modal_damping_ratios(K, D_sqrt, Lambda)
    assert np.max(np.abs(ratios - zeta)) > 0.01
    _, V = modal_frequencies(K, Lambda)
    DV = V.T @ D_sqrt @ V
    assert np.max(np.abs(DV - np.diag(np.diag(DV)))) > 0.01 * np.abs(DV).max()
    # Condition numbers 1000 and 100 (kg vs kg·m² in an SE(3) inertia): off by
    # 10-20 %, and D itself is indefinite.
    K = Q1 @ np.diag([1.0, 31.6, 1000.0]) @ Q1.T
    Lambda = Q2 @ np.diag([0.01, 0.1, 1.0]) @ Q2.T
    D_sqrt = damping_from_ratio_sqrt(K, Lambda, zeta)
    assert np.max(np.abs(modal_damping_ratios(K, D_sqrt, Lambda) - zeta)) > 0.05
    assert np.linalg.eigvalsh(D_sqrt)[0] < 0.0
    assert np.linalg.eigvalsh(damping_from_ratio(K, Lambda, zeta))[0] > 0.0


def test_sqrt_formula_can_be_indefinite() -> None:
    """Λ = diag(1, 0.01), K the same rotated by 45°: the sqrt damping injects energy."""
    c = s = math.sqrt(0.5)
    R = np.array([[c, -s], [s, c]])
    Lambda = np.diag([1.0, 0.01])  # [kg]
    K = R @ np.diag([1.0, 0.01]) @ R.T  # [N/m]
    D_sqrt = damping_from_ratio_sqrt(K, Lambda, 1.0)
    lam, W = np.linalg.eigh(D_sqrt)
    assert lam[0] < -0.05
    # Power of the damper at e = 0, ė along the bad eigenvector: Ė = -ėᵀDė > 0.
    e_dot = W[:, 0]
    assert -(e_dot @ D_sqrt @ e_dot) > 0.0
    # Double diagonalisation stays positive definite on the same pair.
    assert np.linalg.eigvalsh(damping_from_ratio(K, Lambda, 1.0))[0] > 0.0
    np.testing.assert_allclose(
        modal_damping_ratios(K, damping_from_ratio(K, Lambda, 1.0), Lambda), 1.0, rtol=1e-10
    )
    assert np.all(modal_damping_ratios(K, D_sqrt, Lambda) < 0.9)


def test_semi_definite_stiffness_gets_zero_damping_in_its_null_space() -> None:
    rng = np.random.default_rng(4)
    Q = special_ortho_group.rvs(3, random_state=rng)
    K = Q @ np.diag([0.0, 100.0, 250.0]) @ Q.T
    Lambda = random_spd(rng, 3, 0.5, 2.0)
    D = damping_from_ratio(K, Lambda, 0.6)
    omega, V = modal_frequencies(K, Lambda)
    assert omega[0] == pytest.approx(0.0, abs=1e-6)
    lam = np.linalg.eigvalsh(D)
    assert lam[0] == pytest.approx(0.0, abs=1e-9 * lam[-1])
    assert lam[1] > 0.0
    np.testing.assert_allclose(D @ V[:, 0], 0.0, atol=1e-6)
    ratios = modal_damping_ratios(K, D, Lambda)
    assert math.isnan(ratios[0])
    np.testing.assert_allclose(ratios[1:], 0.6, rtol=1e-9)


def test_zero_zeta_gives_zero_damping() -> None:
    K, Lambda = non_commuting_pair(2)
    np.testing.assert_allclose(damping_from_ratio(K, Lambda, 0.0), 0.0, atol=0.0)


def test_validation_messages() -> None:
    K, Lambda = non_commuting_pair(0)
    with pytest.raises(ConfigurationError, match="K must be a non-empty square"):
        damping_from_ratio(np.zeros((3, 2)), Lambda, 0.5)
    with pytest.raises(ConfigurationError, match=r"K must have shape \(3, 3\), got shape \(2, 2\)"):
        damping_from_ratio(np.eye(2), Lambda, 0.5)
    K_asym = K.copy()
    K_asym[0, 1] += 1.0
    with pytest.raises(ConfigurationError, match="K must be symmetric"):
        damping_from_ratio(K_asym, Lambda, 0.5)
    L_asym = Lambda.copy()
    L_asym[2, 0] += 0.1
    with pytest.raises(ConfigurationError, match="Lambda must be symmetric"):
        damping_from_ratio(K, L_asym, 0.5)
    with pytest.raises(ConfigurationError, match="Lambda must be positive definite"):
        damping_from_ratio(K, np.diag([1.0, 0.0, 1.0]), 0.5)
    with pytest.raises(ConfigurationError, match="K must be positive semi-definite"):
        damping_from_ratio(np.diag([1.0, -1.0, 1.0]), Lambda, 0.5)
    with pytest.raises(ConfigurationError, match="zeta must be finite and >= 0"):
        damping_from_ratio(K, Lambda, -0.1)
    with pytest.raises(ConfigurationError, match=r"zeta must be a scalar or have shape \(3,\)"):
        damping_from_ratio(K, Lambda, np.array([0.5, 0.5]))
    with pytest.raises(ConfigurationError, match="K must be finite"):
        damping_from_ratio(np.full((3, 3), np.nan), Lambda, 0.5)
    with pytest.raises(ConfigurationError, match=r"D must have shape \(3, 3\)"):
        modal_damping_ratios(K, np.eye(2), Lambda)
    with pytest.raises(ConfigurationError, match="zeta must be a finite scalar"):
        damping_from_ratio_sqrt(K, Lambda, np.array([0.5, 0.5, 0.5]))  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="K must be positive semi-definite"):
        damping_from_ratio_sqrt(np.diag([1.0, -1.0, 1.0]), Lambda, 0.5)
