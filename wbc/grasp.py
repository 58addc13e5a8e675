r"""Grasp geometry: wrench transforms, grasp matrix and internal wrenches.

Wrenches are ordered ``(f, τ)`` (force [N], then moment [N·m]), like
``pinocchio.Force``. Contact wrench ``λ_i`` is the wrench that contact ``i``
applies to the object, expressed in the contact frame ``C_i`` at the pad
centre (``z`` along the inward normal, see :mod:`wbc.wrench_cone`). The
object wrench is expressed in the object frame ``O`` about its origin:

.. math::

    w_O = G \lambda = \sum_i {}^O\!X^*_{C_i} \lambda_i .
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .exceptions import ConfigurationError, check_count, check_interval
from .wrench_cone import FZ

_ROTATION_ATOL = 1e-6
"""Tolerance of ``‖RᵀR − I‖_max`` and ``|det R − 1|`` when checking rotations."""

_MIN_SQUEEZE_PROJECTION = 1e-6
"""Smallest admissible ``‖P s₀‖ / ‖s₀‖`` for the squeeze direction (see
:func:`internal_wrench_basis`)."""


def _skew(p: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def _check_pose(R: np.ndarray, p: np.ndarray, what: str = "pose") -> tuple[np.ndarray, np.ndarray]:
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    if R.shape != (3, 3):
        raise ConfigurationError(f"{what}: rotation R must have shape (3, 3), got {R.shape}")
    if p.shape != (3,):
        raise ConfigurationError(f"{what}: translation p must have shape (3,), got {p.shape}")
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(p))):
        raise ConfigurationError(f"{what}: R and p must be finite")
    orth = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if orth > _ROTATION_ATOL or abs(det - 1.0) > _ROTATION_ATOL:
        raise ConfigurationError(
            f"{what}: R is not a rotation (max |RᵀR - I| = {orth:.3g}, det R = {det:.6g})"
        )
    return R, p


def adjoint_dual(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    r"""Wrench transform from frame ``C`` to frame ``O`` (dual adjoint).

    Given the pose of ``C`` in ``O`` (``R = R_O_C``, ``p = p_O_C``), a wrench
    ``(f_C, τ_C)`` expressed in ``C`` about ``C``'s origin is, in ``O`` about
    ``O``'s origin,

    .. math::

        f_O = R f_C, \qquad \tau_O = R \tau_C + p \times (R f_C), \qquad
        {}^O\!X^*_C = \begin{bmatrix} R & 0 \\ [p]_\times R & R \end{bmatrix}
                    = \left({}^O\!X_C\right)^{-T}.

    Same as ``pinocchio.SE3(R, p).act(pinocchio.Force(f, τ))`` and
    ``pinocchio.SE3(R, p).toDualActionMatrix()``.

    Args:
        R: Rotation ``R_O_C``, shape ``(3, 3)``.
        p: Position of ``C``'s origin in ``O``, shape ``(3,)`` [m].

    Returns:
        ``X*``, shape ``(6, 6)``.

    Raises:
        ConfigurationError: If ``R`` is not a rotation or a shape is wrong.
    """
    R, p = _check_pose(R, p)
    X = np.zeros((6, 6))
    X[:3, :3] = R
    X[3:, 3:] = R
    X[3:, :3] = _skew(p) @ R
    return X


def grasp_matrix(poses_object_contact: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    r"""Grasp matrix that maps stacked contact wrenches to the object wrench.

    .. math::

        G = \begin{bmatrix} {}^O\!X^*_{C_1} & \cdots & {}^O\!X^*_{C_k} \end{bmatrix},
        \qquad w_O = G \lambda,\quad \lambda = (\lambda_1, \ldots, \lambda_k),

    with ``λ_i`` expressed in contact frame ``C_i`` and ``w_O`` in the object
    frame about its origin. Each block is invertible, so ``G`` has rank 6.

    Args:
        poses_object_contact: ``k ≥ 1`` poses ``(R_O_Ci, p_O_Ci)`` of the
            contact frames in the object frame; shapes ``(3, 3)`` and ``(3,)`` [m].

    Returns:
        ``G``, shape ``(6, 6k)``.

    Raises:
        ConfigurationError: If there is no pose or a pose is invalid.
    """
    poses = list(poses_object_contact)
    if not poses:
        raise ConfigurationError("poses_object_contact must hold at least one pose, got 0")
    blocks = []
    for i, pose in enumerate(poses):
        if len(pose) != 2:
            raise ConfigurationError(f"poses_object_contact[{i}] must be a pair (R, p)")
        R, p = _check_pose(pose[0], pose[1], f"poses_object_contact[{i}]")
        blocks.append(adjoint_dual(R, p))
    return np.hstack(blocks)


class InternalBasis(NamedTuple):
    """Orthonormal basis of the internal wrenches ``null(G)``.

    Attributes:
        squeeze: Unit squeeze direction, shape ``(6k,)``.
        rest: Orthonormal complement of ``squeeze`` in ``null(G)``, shape ``(6k, 6k − 7)``.
        full: ``[squeeze, rest]``, orthonormal basis of ``null(G)``, shape ``(6k, 6k − 6)``.
    """

    squeeze: np.ndarray
    rest: np.ndarray
    full: np.ndarray


def _check_grasp_matrix(G: np.ndarray) -> np.ndarray:
    G = np.asarray(G, dtype=float)
    if G.ndim != 2 or G.shape[0] != 6 or G.shape[1] == 0 or G.shape[1] % 6 != 0:
        raise ConfigurationError(f"G must have shape (6, 6k) with k >= 1, got shape {G.shape}")
    if not np.all(np.isfinite(G)):
        raise ConfigurationError("G must be finite")
    return G


def null_space_basis(G: np.ndarray) -> np.ndarray:
    r"""Orthonormal basis of ``null(G)`` by SVD.

    Singular values below ``max(G.shape) · ε · σ_max`` (the
    ``numpy.linalg.matrix_rank`` default) count as zero.

    Args:
        G: Grasp matrix, shape ``(6, 6k)``.

    Returns:
        ``E`` with ``G E ≈ 0`` and ``Eᵀ E = I``, shape ``(6k, 6k − rank G)``.

    Raises:
        ConfigurationError: If ``G`` has the wrong shape or is not finite.
    """
    G = _check_grasp_matrix(G)
    _, sigma, Vt = np.linalg.svd(G, full_matrices=True)
    tol = max(G.shape) * np.finfo(float).eps * (sigma[0] if sigma.size else 0.0)
    rank = int(np.sum(sigma > tol))
    return Vt[rank:].T.copy()


def internal_wrench_basis(G: np.ndarray, *, squeeze: np.ndarray | None = None) -> InternalBasis:
    r"""Squeeze direction and the other internal wrenches of a grasp.

    Internal wrenches ``λ ∈ null(G)`` load the contacts without moving the
    object. With ``E`` an orthonormal basis of ``null(G)`` (6k − 6 columns,
    :func:`null_space_basis`), the squeeze direction is the candidate ``s₀``
    projected onto ``null(G)`` and normalised,

    .. math::

        \hat s = \frac{E E^T s_0}{\lVert E E^T s_0 \rVert},

    where by default ``s₀`` has normal-force components ``f_z = 1`` at every
    contact and zeros elsewhere. For two contacts with opposite, collinear
    normals ``s₀`` is already internal and ``ŝ = s₀ / √2``. For two hands the
    six internal wrenches are one squeeze, two shears and three opposing
    moments; ``rest`` spans the five non-squeeze ones, in an arbitrary
    orthonormal basis (only its span is meaningful).

    Args:
        G: Grasp matrix, shape ``(6, 6k)``, contact wrenches in contact frames
            (:func:`grasp_matrix`).
        squeeze: Candidate squeeze direction ``s₀``, shape ``(6k,)``; default:
            unit normal force at every contact.

    Returns:
        :class:`InternalBasis` with ``ŝ · s₀ > 0``.

    Raises:
        ConfigurationError: If ``G`` or ``squeeze`` has a wrong shape, or the
            projection of ``s₀`` is tiny (``‖E Eᵀ s₀‖ < 1e-6 ‖s₀‖``): the
            contacts cannot squeeze, e.g. a single contact or parallel normals.
    """
    G = _check_grasp_matrix(G)
    n = G.shape[1]
    E = null_space_basis(G)
    if squeeze is None:
        s0 = np.zeros(n)
        s0[FZ::6] = 1.0
    else:
        s0 = np.asarray(squeeze, dtype=float)
        if s0.shape != (n,):
            raise ConfigurationError(f"squeeze must have shape ({n},), got shape {s0.shape}")
        if not np.all(np.isfinite(s0)) or not np.any(s0):
            raise ConfigurationError(f"squeeze must be finite and non-zero, got squeeze={s0}")
    c = E.T @ s0  # coordinates of the projection in the basis E
    ratio = float(np.linalg.norm(c) / np.linalg.norm(s0))
    if ratio < _MIN_SQUEEZE_PROJECTION:
        raise ConfigurationError(
            "contacts cannot squeeze: the squeeze candidate is (almost) orthogonal to null(G) "
            f"(|projection| / |squeeze| = {ratio:.3g}, {E.shape[1]} internal wrenches)"
        )
    c /= np.linalg.norm(c)
    s_hat = E @ c
    # Orthonormal complement of c in R^m, mapped back through E.
    _, _, Wt = np.linalg.svd(c[None, :], full_matrices=True)
    rest = E @ Wt[1:].T
    return InternalBasis(squeeze=s_hat, rest=rest, full=np.column_stack([s_hat, rest]))


def squeeze_force(wrenches_in_contact: np.ndarray) -> float:
    r"""Squeeze force: mean normal force over the contacts.

    .. math::

        s = \frac{1}{k} \sum_{i=1}^k f_{z,i}

    For two opposed contacts this is ``½ (n₁ᵀ f₁ + n₂ᵀ f₂)``, and the
    component of ``λ`` along the default squeeze direction of
    :func:`internal_wrench_basis` is ``√k · s``.

    Args:
        wrenches_in_contact: Contact wrenches in their contact frames, shape
            ``(k, 6)`` or stacked ``(6k,)`` [N, N·m].

    Returns:
        ``s`` [N].

    Raises:
        ConfigurationError: If the size is not a positive multiple of 6 or a
            value is not finite.
    """
    W = np.asarray(wrenches_in_contact, dtype=float)
    if W.size == 0 or W.size % 6 != 0 or W.ndim > 2 or (W.ndim == 2 and W.shape[1] != 6):
        raise ConfigurationError(
            f"wrenches_in_contact must have shape (k, 6) or (6k,), got shape {W.shape}"
        )
    if not np.all(np.isfinite(W)):
        raise ConfigurationError("wrenches_in_contact must be finite")
    return float(np.mean(W.reshape(-1, 6)[:, FZ]))


def minimum_squeeze(mass: float, mu: float, *, gravity: float = 9.81, n_contacts: int = 2) -> float:
    r"""Smallest squeeze force that holds an object by friction against gravity.

    With gravity tangent to the contact planes, the ``n`` contacts share the
    weight through friction ``Σ |f_t,i| ≤ μ Σ f_z,i = n μ s``, hence

    .. math::

        s \ge s_{\min} = \frac{m g}{n \mu}.

    This is a static bound: it ignores object accelerations, moments and the
    pad size. Pass the inner coefficient ``μ̃`` that the cone uses
    (:func:`wbc.wrench_cone.inner_friction_coefficient`) and keep a margin
    above it when choosing the squeeze setpoint.

    Args:
        mass: Object mass, ``> 0`` [kg].
        mu: Friction coefficient, ``> 0`` [-].
        gravity: Gravitational acceleration, ``> 0`` [m/s²].
        n_contacts: Number of contacts ``n ≥ 1``.

    Returns:
        ``s_min``, the normal force per contact [N].

    Raises:
        ConfigurationError: If a value is out of range.
    """
    mass, mu, gravity = (
        check_interval(name, value, 0.0, math.inf, brackets="()")
        for name, value in (("mass", mass), ("mu", mu), ("gravity", gravity))
    )
    return mass * gravity / (check_count("n_contacts", n_contacts, 1) * mu)
