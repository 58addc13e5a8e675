"""Tests of wbc.wrench_cone: the rows against the vertex model and an LP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from wbc.exceptions import ConfigurationError
from wbc.wrench_cone import (
    FX,
    FY,
    FZ,
    MX,
    MY,
    MZ,
    cone_margin,
    cone_margins,
    contact_wrench_cone,
    contact_wrench_cone_generators,
    friction_pyramid,
    inner_friction_coefficient,
)

MU, X, Y = 0.6, 0.04, 0.025
CORNERS = np.array([[sx * X, sy * Y, 0.0] for sx in (1, -1) for sy in (1, -1)])


def corner_wrench(forces: np.ndarray) -> np.ndarray:
    """Wrench about the pad centre of corner forces, shape (4, 3) -> (6,)."""
    return np.concatenate([forces.sum(axis=0), np.cross(CORNERS, forces).sum(axis=0)])


def lp_admissible(w: np.ndarray, mu: float = MU) -> bool:
    """Exist four corner forces in the square pyramid whose wrench is ``w``?"""
    # Variables: (f_x, f_y, f_z) of each corner, 12 in all.
    A_eq = np.zeros((6, 12))
    for c, p in enumerate(CORNERS):
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1.0
            A_eq[:3, 3 * c + j] = e
            A_eq[3:, 3 * c + j] = np.cross(p, e)
    A_ub = []
    for c in range(4):
        for j in (0, 1):
            for sign in (1.0, -1.0):
                row = np.zeros(12)
                row[3 * c + j] = sign
                row[3 * c + 2] = -mu
                A_ub.append(row)
    res = linprog(
        np.zeros(12),
        A_ub=np.array(A_ub),
        b_ub=np.zeros(len(A_ub)),
        A_eq=A_eq,
        b_eq=w,
        bounds=[(None, None)] * 12,
        method="highs",
    )
    assert res.status in (0, 2), res.message
    return res.status == 0


def test_component_indices() -> None:
    assert (FX, FY, FZ, MX, MY, MZ) == (0, 1, 2, 3, 4, 5)


def test_shape_and_generators_inside() -> None:
    U = contact_wrench_cone(MU, X, Y)
    assert U.shape == (16, 6)
    S = contact_wrench_cone_generators(MU, X, Y)
    assert S.shape == (16, 6)
    assert np.max(U @ S.T) <= 1e-12
    # Each row is a facet: at least 5 linearly independent rays lie on it.
    for k in range(16):
        tight = S[np.abs(U[k] @ S.T) < 1e-12]
        assert np.linalg.matrix_rank(tight) == 5, k


def test_rows_are_the_facets_of_the_vertex_model() -> None:
    """Convex hull of the rays at f_z = 1 has exactly the 16 rows as facets."""
    U = contact_wrench_cone(MU, X, Y)
    S = contact_wrench_cone_generators(MU, X, Y)
    rest = [FX, FY, MX, MY, MZ]
    hull = ConvexHull(S[:, rest])
    rows = np.zeros((hull.equations.shape[0], 6))
    rows[:, rest] = hull.equations[:, :5]
    rows[:, FZ] = hull.equations[:, 5]  # n . x + d <= 0 with x at f_z = 1
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    facets = np.unique(np.round(rows, 8), axis=0)
    U_unit = U / np.linalg.norm(U, axis=1, keepdims=True)
    assert facets.shape[0] == 16
    dist = np.linalg.norm(facets[:, None, :] - U_unit[None, :, :], axis=2)
    assert np.all(dist.min(axis=1) < 1e-7)
    assert np.all(dist.min(axis=0) < 1e-7)


def test_sampled_corner_forces_are_admissible() -> None:
    rng = np.random.default_rng(0)
    U = contact_wrench_cone(MU, X, Y)
    for _ in range(2000):
        fz = rng.exponential(size=4) * rng.choice([0.0, 1.0], size=4, p=[0.2, 0.8])
        # Tangential forces anywhere in the square, often on its border.
        ft = MU * fz[:, None] * np.clip(rng.uniform(-1.3, 1.3, size=(4, 2)), -1, 1)
        w = corner_wrench(np.column_stack([ft, fz]))
        scale = max(1.0, float(np.abs(w).max()))
        assert np.max(U @ w) <= 1e-9 * scale


def _samples(rng: np.random.Generator, U: np.ndarray) -> np.ndarray:
    """Random wrenches at f_z = 1, with gauges spread around the boundary."""
    rest = np.array([FX, FY, MX, MY, MZ])
    scales = np.array([MU, MU, Y, X, MU * (X + Y)])
    out = []
    # Random directions, scaled to a gauge in [0.3, 1.7].
    for _ in range(500):
        d = np.zeros(6)
        d[rest] = rng.normal(size=5) * scales
        w = np.zeros(6)
        w[FZ] = 1.0
        gauge = np.max((U @ d) / -U[:, FZ])  # cone_margin of (d + e_z) is 1 - gauge
        w += d * rng.uniform(0.3, 1.7) / gauge
        out.append(w * rng.uniform(0.1, 10.0))
    # For each facet: its centre just inside and just outside (makes every row bind).
    S = contact_wrench_cone_generators(MU, X, Y)
    for k in range(16):
        centre = S[np.abs(U[k] @ S.T) < 1e-12].mean(axis=0)
        centre /= centre[FZ]
        for factor in (0.98, 1.02):
            w = centre.copy()
            w[rest] *= factor
            out.append(w)
    # A few with non-positive normal force.
    for _ in range(10):
        w = rng.normal(size=6) * 0.1
        w[FZ] = -abs(w[FZ])
        out.append(w)
    return np.array(out)


def test_rows_agree_with_lp() -> None:
    rng = np.random.default_rng(1)
    U = contact_wrench_cone(MU, X, Y)
    W = _samples(rng, U)
    margins = cone_margins(U, W)
    decided = np.abs(margins) > 1e-4
    assert np.count_nonzero(~decided) == 0
    inside_rows = U @ W.T <= 0.0
    binding_in: set[int] = set()
    binding_out: set[int] = set()
    for j, w in enumerate(W):
        by_rows = bool(np.all(inside_rows[:, j]))
        assert by_rows == (margins[j] > 0)
        assert by_rows == lp_admissible(w), (w, margins[j])
        if w[FZ] > 0:
            k = int(np.argmax((U @ w) / -U[:, FZ]))
            (binding_in if by_rows else binding_out).add(k)
    n_in = int(np.count_nonzero(margins > 0))
    assert 0.3 * len(W) < n_in < 0.7 * len(W)
    assert binding_in == set(range(16))
    assert binding_out == set(range(16))


def test_separate_limits_are_not_conservative() -> None:
    """Friction saturated plus a torsion: pyramid + CoP accept, the CWC and the LP reject.

    With ``f_x = f_y = μ f_z`` every corner force sits on its pyramid's edge, so the
    pad cannot produce any torsion; with ``f_x = μ f_z`` alone it still can, up to
    ``μ X f_z`` (through the corners' ``f_y``).
    """
    fz = 10.0
    w = np.array([MU * fz, MU * fz, fz, 0.0, 0.0, 0.05 * MU * min(X, Y) * fz])
    plain = np.vstack([friction_pyramid(MU), contact_wrench_cone(MU, X, Y)[4:8]])
    assert np.all(plain @ w <= 0.0)
    assert np.max(contact_wrench_cone(MU, X, Y) @ w) > 0.0
    assert not lp_admissible(w)
    w = np.array([MU * fz, 0.0, fz, 0.0, 0.0, MU * X * fz])
    assert cone_margin(contact_wrench_cone(MU, X, Y), w) == pytest.approx(0.0, abs=1e-12)
    assert lp_admissible(w)
    w[MZ] *= 1.05
    assert np.all(plain @ w <= 0.0)
    assert not lp_admissible(w)


def test_margin_of_hand_made_wrenches() -> None:
    U = contact_wrench_cone(MU, X, Y)
    fz = 7.0
    assert cone_margin(U, np.array([0, 0, fz, 0, 0, 0])) == pytest.approx(1.0)
    assert cone_margin(U, np.array([MU * fz, 0, fz, 0, 0, 0])) == pytest.approx(0.0, abs=1e-12)
    assert cone_margin(U, np.array([0, -MU * fz, fz, 0, 0, 0])) == pytest.approx(0.0, abs=1e-12)
    assert cone_margin(U, np.array([0.5 * MU * fz, 0, fz, 0, 0, 0])) == pytest.approx(0.5)
    # CoP on the pad edge y = +Y: tau_x = +Y f_z (tau = p x f).
    assert cone_margin(U, np.array([0, 0, fz, Y * fz, 0, 0])) == pytest.approx(0.0, abs=1e-12)
    assert cone_margin(U, np.array([0, 0, fz, 0, -X * fz, 0])) == pytest.approx(0.0, abs=1e-12)
    # Pure torsion: max |tau_z| = mu (X + Y) f_z.
    tz = MU * (X + Y) * fz
    assert cone_margin(U, np.array([0, 0, fz, 0, 0, tz])) == pytest.approx(0.0, abs=1e-12)
    assert cone_margin(U, np.array([0, 0, fz, 0, 0, -2 * tz])) == pytest.approx(-1.0)
    assert cone_margin(U, np.array([2 * MU * fz, 0, fz, 0, 0, 0])) == pytest.approx(-1.0)
    assert cone_margin(U, np.array([0, 0, 0.0, 0, 0, 0])) == -math.inf
    assert cone_margin(U, np.array([0, 0, -1.0, 0, 0, 0])) == -math.inf
    # Works for the plain pyramid too, and the vectorised variant agrees.
    P = friction_pyramid(MU, unilateral=True)
    assert P.shape == (5, 6)
    assert cone_margin(P, np.array([0.3 * MU, 0.0, 1.0, 5.0, 5.0, 5.0])) == pytest.approx(0.7)
    W = np.array([[0, 0, 1.0, 0, 0, 0], [MU, 0, 1.0, 0, 0, 0]])
    np.testing.assert_allclose(cone_margins(U, W), [1.0, 0.0], atol=1e-12)


def test_margin_equals_sign_of_rows_on_random_admissible() -> None:
    rng = np.random.default_rng(2)
    U = contact_wrench_cone(MU, X, Y)
    fz = rng.uniform(0.1, 1.0, size=(300, 4))
    ft = MU * fz[:, :, None] * rng.uniform(-1, 1, size=(300, 4, 2))
    W = np.array([corner_wrench(np.column_stack([ft[i], fz[i]])) for i in range(300)])
    m = cone_margins(U, W)
    assert np.all(m >= -1e-12)
    assert np.all(m <= 1.0 + 1e-12)


def test_friction_pyramid_rows() -> None:
    P = friction_pyramid(MU)
    assert P.shape == (4, 6)
    np.testing.assert_array_equal(P, contact_wrench_cone(MU, X, Y)[:4])
    assert np.all(P[:, MX:] == 0.0)


@pytest.mark.parametrize("n", [3, 4, 6, 8, 16])
def test_inner_friction_coefficient_inscribed(n: int) -> None:
    mu = 0.8
    mu_inner = inner_friction_coefficient(mu, n_facets=n)
    assert mu_inner == pytest.approx(mu * math.cos(math.pi / n))
    # Vertices of the n-gon with apothem mu_inner lie on the circle of radius mu.
    angles = (np.arange(n) + 0.5) * 2 * math.pi / n
    normals = np.column_stack([np.cos(angles), np.sin(angles)])
    # Vertex between facets j and j+1: solve n_j . v = n_{j+1} . v = mu_inner.
    for j in range(n):
        A = np.vstack([normals[j], normals[(j + 1) % n]])
        v = np.linalg.solve(A, [mu_inner, mu_inner])
        assert np.linalg.norm(v) == pytest.approx(mu)


def test_square_pyramid_needs_the_cos_factor() -> None:
    mu = 0.5
    corner = np.array([mu, mu])  # square pyramid with mu_tilde = mu
    assert np.linalg.norm(corner) > mu
    mt = inner_friction_coefficient(mu)
    assert np.linalg.norm([mt, mt]) == pytest.approx(mu)
    assert inner_friction_coefficient(mu, safety=0.9) == pytest.approx(0.9 * mu / math.sqrt(2))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, X, Y), "mu = 0.0 is outside"),
        ((-0.5, X, Y), "mu = -0.5 is outside"),
        ((math.nan, X, Y), "mu = nan is outside"),
        ((MU, 0.0, Y), "half_length = 0.0 is outside"),
        ((MU, X, -1.0), "half_width = -1.0 is outside"),
    ],
)
def test_cone_validation(args: tuple[float, float, float], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        contact_wrench_cone(*args)
    with pytest.raises(ConfigurationError, match=match):
        contact_wrench_cone_generators(*args)


def test_other_validation() -> None:
    with pytest.raises(ConfigurationError, match=r"mu = 0 is outside \(0, inf\)"):
        friction_pyramid(0)
    with pytest.raises(ConfigurationError, match="mu = -1 is outside"):
        inner_friction_coefficient(-1)
    with pytest.raises(ConfigurationError, match="n_facets = 2 must be an integer >= 3"):
        inner_friction_coefficient(0.5, n_facets=2)
    with pytest.raises(ConfigurationError, match="n_facets = 4.5 must be an integer >= 3"):
        inner_friction_coefficient(0.5, n_facets=4.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match=r"safety = 0.0 is outside \(0, 1\]"):
        inner_friction_coefficient(0.5, safety=0.0)
    with pytest.raises(ConfigurationError, match="safety = 1.5 is outside"):
        inner_friction_coefficient(0.5, safety=1.5)
    U = contact_wrench_cone(MU, X, Y)
    with pytest.raises(ConfigurationError, match=r"shape \(6,\), got shape \(5,\)"):
        cone_margin(U, np.zeros(5))
    with pytest.raises(ConfigurationError, match="wrench must be finite"):
        cone_margin(U, np.array([0, 0, 1, 0, 0, np.inf]))
    bad = U.copy()
    bad[3, FZ] = 0.0
    with pytest.raises(ConfigurationError, match=r"row 3 .*U\[3, FZ\]=0.0"):
        cone_margin(bad, np.array([0, 0, 1.0, 0, 0, 0]))
    with pytest.raises(ConfigurationError, match=r"shape \(N, 6\)"):
        cone_margins(U, np.zeros(6))
