"""Tests of wbc.grasp: wrench transforms, grasp matrix, internal wrenches."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from wbc.exceptions import ConfigurationError
from wbc.grasp import (
    InternalBasis,
    adjoint_dual,
    grasp_matrix,
    internal_wrench_basis,
    minimum_squeeze,
    null_space_basis,
    squeeze_force,
)
from wbc.wrench_cone import FZ


def random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3) * 0.2


def opposed_pads(half_width: float = 0.1) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two pads on the ±y faces of a box, normals pointing inward (toward the centre)."""
    # Left pad at +y: its z axis (inward) is -y. Right pad at -y: z axis is +y.
    R_left = Rotation.from_euler("x", 90, degrees=True).as_matrix()  # z -> -y
    R_right = Rotation.from_euler("x", -90, degrees=True).as_matrix()  # z -> +y
    np.testing.assert_allclose(R_left[:, 2], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(R_right[:, 2], [0, 1, 0], atol=1e-15)
    return [
        (R_left, np.array([0.0, half_width, 0.0])),
        (R_right, np.array([0.0, -half_width, 0.0])),
    ]


def test_adjoint_dual_matches_pinocchio() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        R, p = random_pose(rng)
        X = adjoint_dual(R, p)
        M = pin.SE3(R, p)
        np.testing.assert_allclose(X, M.toDualActionMatrix(), atol=1e-14)
        np.testing.assert_allclose(X, M.toActionMatrixInverse().T, atol=1e-14)
        w = rng.normal(size=6)
        np.testing.assert_allclose(X @ w, M.act(pin.Force(w[:3], w[3:])).vector, atol=1e-14)
        # Power is frame independent: (X* w) . (X v) = w . v.
        v = rng.normal(size=6)
        assert (X @ w) @ (M.toActionMatrix() @ v) == pytest.approx(w @ v)


def test_adjoint_dual_explicit() -> None:
    R = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    p = np.array([1.0, 0.0, 0.0])
    w_C = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # unit force along x_C = y_O
    np.testing.assert_allclose(adjoint_dual(R, p) @ w_C, [0, 1, 0, 0, 0, 1], atol=1e-15)


def test_grasp_matrix_brute_force() -> None:
    rng = np.random.default_rng(1)
    for k in (1, 2, 3, 4):
        poses = [random_pose(rng) for _ in range(k)]
        G = grasp_matrix(poses)
        assert G.shape == (6, 6 * k)
        lam = rng.normal(size=6 * k)
        force = np.zeros(3)
        moment = np.zeros(3)
        for i, (R, p) in enumerate(poses):
            f_C, tau_C = lam[6 * i : 6 * i + 3], lam[6 * i + 3 : 6 * i + 6]
            force += R @ f_C
            moment += R @ tau_C + np.cross(p, R @ f_C)
        np.testing.assert_allclose(G @ lam, np.concatenate([force, moment]), atol=1e-13)
        assert np.linalg.matrix_rank(G) == 6


@pytest.mark.parametrize("k", [2, 3, 4])
def test_internal_basis_random_poses(k: int) -> None:
    rng = np.random.default_rng(10 + k)
    G = grasp_matrix([random_pose(rng) for _ in range(k)])
    basis = internal_wrench_basis(G)
    assert isinstance(basis, InternalBasis)
    assert basis.full.shape == (6 * k, 6 * k - 6)
    assert basis.rest.shape == (6 * k, 6 * k - 7)
    assert basis.squeeze.shape == (6 * k,)
    np.testing.assert_allclose(G @ basis.full, 0.0, atol=1e-12)
    np.testing.assert_allclose(basis.full.T @ basis.full, np.eye(6 * k - 6), atol=1e-12)
    np.testing.assert_allclose(basis.full[:, 0], basis.squeeze)
    np.testing.assert_allclose(basis.full[:, 1:], basis.rest)
    # The squeeze is the projection of "unit normal force everywhere".
    s0 = np.zeros(6 * k)
    s0[FZ::6] = 1.0
    E = null_space_basis(G)
    proj = E @ (E.T @ s0)
    np.testing.assert_allclose(basis.squeeze, proj / np.linalg.norm(proj), atol=1e-12)
    assert basis.squeeze @ s0 > 0.0


def test_squeeze_of_opposed_contacts() -> None:
    G = grasp_matrix(opposed_pads())
    s0 = np.zeros(12)
    s0[[FZ, 6 + FZ]] = 1.0
    np.testing.assert_allclose(G @ s0, 0.0, atol=1e-15)  # already internal
    basis = internal_wrench_basis(G)
    np.testing.assert_allclose(basis.squeeze, s0 / math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(G @ basis.full, 0.0, atol=1e-12)
    # 1 squeeze + 5 others (2 shears, 3 opposing moments), all internal.
    assert basis.rest.shape == (12, 5)
    np.testing.assert_allclose(basis.rest.T @ basis.squeeze, 0.0, atol=1e-12)
    # A squeeze of s newtons is the null-space component sqrt(2) s.
    lam = 7.5 * s0
    assert squeeze_force(lam) == pytest.approx(7.5)
    assert squeeze_force(lam.reshape(2, 6)) == pytest.approx(7.5)
    assert basis.squeeze @ lam == pytest.approx(math.sqrt(2) * 7.5)


def test_parallel_normals_cannot_squeeze() -> None:
    R = np.eye(3)
    G = grasp_matrix([(R, np.array([0.1, 0.0, 0.0])), (R, np.array([-0.1, 0.05, 0.0]))])
    with pytest.raises(ConfigurationError, match="contacts cannot squeeze"):
        internal_wrench_basis(G)
    with pytest.raises(ConfigurationError, match="contacts cannot squeeze"):
        internal_wrench_basis(grasp_matrix([(R, np.zeros(3))]))


def test_custom_squeeze_candidate() -> None:
    G = grasp_matrix(opposed_pads())
    s0 = np.zeros(12)
    s0[[FZ, 6 + FZ]] = [1.0, 3.0]  # unequal: only the equal part is internal
    basis = internal_wrench_basis(G, squeeze=s0)
    expected = np.zeros(12)
    expected[[FZ, 6 + FZ]] = 1.0 / math.sqrt(2)
    np.testing.assert_allclose(basis.squeeze, expected, atol=1e-12)
    with pytest.raises(ConfigurationError, match=r"squeeze must have shape \(12,\)"):
        internal_wrench_basis(G, squeeze=np.ones(6))


def test_minimum_squeeze() -> None:
    assert minimum_squeeze(1.5, 0.5) == pytest.approx(1.5 * 9.81 / (2 * 0.5))
    assert minimum_squeeze(2.0, 0.4, gravity=10.0, n_contacts=4) == pytest.approx(12.5)
    # Static check: at s_min, the weight needs exactly the full friction of every contact.
    m, mu = 1.2, 0.6
    s = minimum_squeeze(m, mu)
    assert 2 * mu * s == pytest.approx(m * 9.81)


def test_validation_messages() -> None:
    with pytest.raises(ConfigurationError, match=r"mass = 0 is outside \(0, inf\)"):
        minimum_squeeze(0, 0.5)
    with pytest.raises(ConfigurationError, match="mu = -0.5 is outside"):
        minimum_squeeze(1.0, -0.5)
    with pytest.raises(ConfigurationError, match="gravity = 0.0 is outside"):
        minimum_squeeze(1.0, 0.5, gravity=0.0)
    with pytest.raises(ConfigurationError, match="n_contacts = 0 must be an integer >= 1"):
        minimum_squeeze(1.0, 0.5, n_contacts=0)
    with pytest.raises(ConfigurationError, match=r"R is not a rotation"):
        adjoint_dual(2 * np.eye(3), np.zeros(3))
    with pytest.raises(ConfigurationError, match=r"translation p must have shape \(3,\)"):
        adjoint_dual(np.eye(3), np.zeros(2))
    with pytest.raises(ConfigurationError, match=r"poses_object_contact\[1\]: R is not a rotation"):
        grasp_matrix([(np.eye(3), np.zeros(3)), (np.diag([1.0, 1.0, -1.0]), np.zeros(3))])
    with pytest.raises(ConfigurationError, match="at least one pose"):
        grasp_matrix([])
    with pytest.raises(ConfigurationError, match=r"G must have shape \(6, 6k\)"):
        internal_wrench_basis(np.zeros((6, 7)))
    with pytest.raises(ConfigurationError, match=r"wrenches_in_contact must have shape"):
        squeeze_force(np.zeros(5))
