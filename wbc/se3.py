"""SE(3) algebra on homogeneous matrices, compiled (:mod:`wbc.jit`).

Poses are ``(4, 4)`` homogeneous arrays; twists ``ξ = (v, ω)`` ``(6,)``
[m, rad], linear part first as in Pinocchio. ``log3``/``se3_log`` and
``se3_exp`` match ``pinocchio.log3``/``log6``/``exp6`` (checked in
``tests/test_kernels.py``), with series below 1e-3 rad where the closed forms
lose digits; :func:`pose_error` is the world-frame error the tasks use,
``(p − p_d, log(R R_dᵀ))``.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel, warms
from .linalg import copy_matrix, matmul


@kernel
def homogeneous_into(R: np.ndarray, p: np.ndarray, T: np.ndarray) -> None:
    """``T ← [[R, p], [0, 1]]`` ``(4, 4)``."""
    for r in range(3):
        for c in range(3):
            T[r, c] = R[r, c]
        T[r, 3] = p[r]
        T[3, r] = 0.0
    T[3, 3] = 1.0


@kernel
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


@kernel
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


@kernel
def pose_error_pullback(e: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    r"""``out = (∂ė/∂ν)ᵀ y`` ``(6,)``: a covector ``y`` ``(6,)`` of the pose error
    :func:`pose_error` ``e`` ``(6,)`` pulled back to the world-frame twist ``ν = (ṗ, ω)``.

    With ``e = (p − p_d, θ)``, ``θ = log(R R_dᵀ)`` and the reference fixed,
    ``ė = (ṗ, J_l⁻¹(θ) ω)`` (a left perturbation ``ω`` of ``R``), so
    ``yᵀ ė = outᵀ ν`` with

    .. math::

        out = \begin{pmatrix} y_t \\ J_l^{-T}(θ)\, y_r \end{pmatrix},
        \qquad J_l^{-T}(θ) = I + \tfrac12 [θ]_× + β [θ]_×^2,
        \quad β = \frac{1 − (θ/2)\cot(θ/2)}{θ^2}

    (the ``V⁻¹`` of :func:`se3_log`, transposed; a Taylor series below 1e-3
    rad). For ``y = K e`` it is the gradient of ``½ eᵀ K e`` in ``ν``; when
    the rotational block of ``K`` is isotropic and uncoupled, ``J_l⁻ᵀ(θ) θ = θ``
    leaves ``y_r`` unchanged.
    """
    t2 = e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
    if t2 < 1e-6:
        beta = 1.0 / 12.0 + t2 / 720.0
    else:
        half = 0.5 * np.sqrt(t2)
        beta = (1.0 - half * np.cos(half) / np.sin(half)) / t2
    S, S2 = _skew_square_terms(e[3:])
    for r in range(3):
        out[r] = y[r]
        s = y[3 + r]
        for c in range(3):
            s += (0.5 * S[r, c] + beta * S2[r, c]) * y[3 + c]
        out[3 + r] = s


@kernel
def _skew_square_terms(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[ω]×`` and ``[ω]×²`` ``(3, 3)``."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 2] = -w[2], w[1], -w[0]
    S[1, 0], S[2, 0], S[2, 1] = w[2], -w[1], w[0]
    return S, matmul(S, S)


@kernel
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


@kernel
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


@kernel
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
    copy_matrix(matmul(T0, step), out)


@kernel
def _is_approx(a: np.ndarray, b: np.ndarray, prec: float) -> bool:
    """Eigen's ``isApprox``: ``‖a − b‖ ≤ prec · min(‖a‖, ‖b‖)`` (Frobenius)."""
    d = na = nb = 0.0
    for x in range(a.shape[0]):
        for y in range(a.shape[1]):
            d += (a[x, y] - b[x, y]) ** 2
            na += a[x, y] ** 2
            nb += b[x, y] ** 2
    return np.sqrt(d) <= prec * np.sqrt(min(na, nb))


@kernel
def se3_is_approx(T0: np.ndarray, T1: np.ndarray, prec: float) -> bool:
    """``pin.SE3.isApprox`` of two homogeneous poses: rotations and translations apart."""
    return _is_approx(T0[:3, :3], T1[:3, :3], prec) and _is_approx(T0[:3, 3:], T1[:3, 3:], prec)


def rotation_angles(R: np.ndarray) -> np.ndarray:
    r"""Angle [rad] of each rotation matrix in ``R`` ``(..., 3, 3)``, shape ``(...)``.

    .. math:: θ = \operatorname{atan2}\big(\tfrac12 \|\operatorname{vee}(R − R^T)\|,
        \tfrac12 (\operatorname{tr} R − 1)\big),

    accurate to round-off also near 0, where ``arccos`` of the trace alone
    loses half the digits (``sin θ`` and ``cos θ`` of the axis-angle form).
    """
    sine = 0.5 * np.sqrt(
        (R[..., 2, 1] - R[..., 1, 2]) ** 2
        + (R[..., 0, 2] - R[..., 2, 0]) ** 2
        + (R[..., 1, 0] - R[..., 0, 1]) ** 2
    )
    cosine = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    return np.arctan2(sine, cosine)


@warms
def _warm_up() -> None:
    pose_error(np.eye(4), np.eye(4), np.zeros(6))
    pose_error_pullback(np.zeros(6), np.zeros(6), np.zeros(6))
