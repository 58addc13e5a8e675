"""Validation of gain matrices (stiffness, damping) shared by tasks and controllers."""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import ConfigurationError


def gain_matrix(value: ArrayLike, n: int, name: str, *, definite: bool) -> np.ndarray:
    """A gain as a symmetric ``(n, n)`` matrix from a scalar, ``(n,)`` or ``(n, n)``.

    Args:
        value: The gain.
        n: Its dimension.
        name: Parameter name, for the error messages.
        definite: Require positive definite (else positive semi-definite).

    Raises:
        ConfigurationError: If the shape is wrong, a value is not finite, the
            matrix is not symmetric, or not (semi-)definite.
    """
    K = np.asarray(value, dtype=float)
    if K.ndim == 0:
        K = float(K) * np.eye(n)
    elif K.shape == (n,):
        K = np.diag(K)
    if K.shape != (n, n):
        raise ConfigurationError(
            f"{name} must be a scalar, shape ({n},) or ({n}, {n}), got shape {K.shape}"
        )
    if not np.all(np.isfinite(K)):
        raise ConfigurationError(f"{name} must be finite, got {name}={K.tolist()}")
    asym = float(np.max(np.abs(K - K.T)))
    if asym > 1e-9 * max(1.0, float(np.max(np.abs(K)))):
        raise ConfigurationError(f"{name} must be symmetric, max |{name} - {name}^T| = {asym:.3g}")
    K = 0.5 * (K + K.T)
    lam = np.linalg.eigvalsh(K)
    scale = max(float(np.max(np.abs(lam))), 1.0)
    if definite and lam[0] <= 0.0:
        raise ConfigurationError(
            f"{name} must be positive definite, smallest eigenvalue of {name} = {lam[0]:.3g}"
        )
    if not definite and lam[0] < -1e-12 * scale:
        raise ConfigurationError(
            f"{name} must be positive semi-definite, smallest eigenvalue of {name} = {lam[0]:.3g}"
        )
    return K


def check_vector(value: ArrayLike, n: int, name: str) -> np.ndarray:
    """A finite ``(n,)`` vector (copied)."""
    x = np.array(value, dtype=float)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise ConfigurationError(f"{name} must be finite with shape ({n},), got {value!r}")
    return x


@overload
def check_damping_ratio(value: None, name: str = ...) -> None: ...
@overload
def check_damping_ratio(value: float, name: str = ...) -> float: ...
def check_damping_ratio(value: float | None, name: str = "damping_ratio") -> float | None:
    """A damping ratio ``ζ`` as a float (``None`` passes through).

    Raises:
        ConfigurationError: If it is not a finite scalar ``≥ 0`` (the message names it).
    """
    if value is None:
        return None
    if not isinstance(value, (int, float, np.floating)) or not np.isfinite(value) or value < 0:
        raise ConfigurationError(f"{name} must be finite and >= 0, got {value!r}")
    return float(value)


def check_gain(name: str, value: float) -> float:
    """A scalar gain (a stiffness, a damping, a force limit) as a float, finite and ``≥ 0``.

    Raises:
        ConfigurationError: If it is not (the message names it and its value).
    """
    if not math.isfinite(value) or value < 0:  # math: a setter may run every tick
        raise ConfigurationError(f"{name} must be finite and >= 0, got {value!r}")
    return float(value)


def check_period(dt: float) -> float:
    """A control period ``dt`` [s] as a float: finite and ``> 0``.

    Raises:
        ConfigurationError: If it is not (the message gives its value).
    """
    if not np.isfinite(dt) or dt <= 0:
        raise ConfigurationError(f"dt must be > 0, got {dt!r}")
    return float(dt)


def check_rate(value: float, name: str) -> float:
    """A rate limit as a float: ``> 0``, ``inf`` for none.

    Raises:
        ConfigurationError: If it is not ``> 0`` (NaN included).
    """
    if not isinstance(value, (int, float, np.floating)) or not value > 0:
        raise ConfigurationError(f"{name} must be > 0, got {value!r}")
    return float(value)


def spatial_stiffness(
    translational: ArrayLike | None,
    rotational: ArrayLike | None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Block-diagonal ``(6, 6)`` stiffness ``diag(K_t, K_r)`` of a pose spring.

    Args:
        translational: ``K_t`` [N/m], scalar, ``(3,)`` or ``(3, 3)`` SPD; ``None``
            keeps the block of ``out``.
        rotational: ``K_r`` [N·m/rad], the same; ``None`` keeps the block of ``out``.
        out: Written in place when given (both blocks are checked before either
            is written, so a rejected value changes nothing).

    Raises:
        ConfigurationError: If a block is not symmetric positive definite.
    """
    K = np.zeros((6, 6)) if out is None else out
    blocks = [
        (rows, gain_matrix(value, 3, name, definite=True))
        for rows, value, name in (
            (slice(0, 3), translational, "translational_stiffness"),
            (slice(3, 6), rotational, "rotational_stiffness"),
        )
        if value is not None
    ]
    for rows, block in blocks:
        K[rows, rows] = block
    return K


def damping_choice(
    damping: ArrayLike | None, damping_ratio: float | None, n: int
) -> tuple[np.ndarray | None, float | None]:
    """Either a fixed damping matrix or a damping ratio (``ζ = 1`` when neither is given)."""
    if damping is not None and damping_ratio is not None:
        raise ConfigurationError(
            f"give damping or damping_ratio, not both (damping={damping!r}, "
            f"damping_ratio={damping_ratio!r})"
        )
    if damping is not None:
        return gain_matrix(damping, n, "damping", definite=False), None
    zeta = check_damping_ratio(damping_ratio)
    return None, 1.0 if zeta is None else zeta
