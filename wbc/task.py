r"""Task base classes: a task adds a weighted least-squares term on ``x``.

.. math::

    \tfrac12 \| W^{1/2} (A x - b) \|^2

Two levels, as in mink: :class:`Task` only yields an :class:`Objective`;
:class:`AccelerationTask` builds it from a Jacobian, its drift and a desired
acceleration, ``A = J S_qdd``, ``b = a_des − J̇v``.

The formulation adds each task to the QP's cost with :meth:`Task.add_to`,
``H += AᵀWA`` and ``g −= AᵀWb`` in place, at every assembly. The default goes
through :meth:`Task.compute`, so a new task only has to write ``compute``
(NumPy; it costs only itself). A built-in task with structure (a block of
``x`` only, rows that are fixed while the grasp lasts) writes ``add_to`` as
one call of its compiled kernel on ``H`` and ``g``; its ``compute`` gives the
same cost in least-squares form, for inspection and tests.

Settings are plain attributes: a change takes effect at the next tick and
costs nothing else.
"""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .layout import Context
from .linalg import add_least_squares, finite
from .se3 import pose_error as pose_error_kernel


class Objective(NamedTuple):
    """Least-squares term ``½ ‖A x − b‖²_W``.

    Attributes:
        A: Shape ``(m, n)``.
        b: Shape ``(m,)``.
        weight: Scalar or per-row weights ``(m,)``, non-negative.
    """

    A: np.ndarray
    b: np.ndarray
    weight: float | np.ndarray = 1.0

    @classmethod
    def empty(cls, n: int) -> Objective:
        """An objective with no rows."""
        return cls(np.zeros((0, n)), np.zeros(0), 1.0)


def check_weight(weight: float | np.ndarray, name: str = "weight") -> float | np.ndarray:
    """Validate a task weight (scalar or vector, finite, non-negative)."""
    w = np.asarray(weight, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ConfigurationError(f"{name} must be finite and non-negative, got {weight!r}")
    return float(w) if w.ndim == 0 else w


def pose_error(T_world_object: pin.SE3, T_world_target: pin.SE3) -> np.ndarray:
    """``(p − p_d, log(R R_dᵀ))`` in the world frame, shape ``(6,)`` [m, rad]."""
    e = np.empty(6)
    pose_error_kernel(T_world_object.homogeneous, T_world_target.homogeneous, e)
    return e


def check_pose_reference(
    T_world_target: pin.SE3,
    velocity: np.ndarray | None = None,
    acceleration: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated copies of a pose reference: the pose as a homogeneous matrix
    ``(4, 4)``, the twist ``(6,)`` and its derivative ``(6,)``.

    Raises:
        ConfigurationError: If the pose is not a finite ``pinocchio.SE3`` or a
            twist is not finite with shape ``(6,)``; the message names it.
    """
    if not isinstance(T_world_target, pin.SE3):
        raise ConfigurationError(
            f"target must be a pinocchio.SE3, got {type(T_world_target).__name__}"
        )
    pose = np.array(T_world_target.homogeneous)  # the copy the caller keeps
    if not finite(pose.reshape(-1)):
        raise ConfigurationError(f"target pose must be finite, got {T_world_target}")
    twists = []
    for name, value in (("velocity", velocity), ("acceleration", acceleration)):
        arr = np.zeros(6) if value is None else np.array(value, dtype=float)
        if arr.shape != (6,) or not finite(arr):
            raise ConfigurationError(f"target {name} must be finite with shape (6,), got {value!r}")
        twists.append(arr)
    return pose, twists[0], twists[1]


def add_objective(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    weight: float | np.ndarray,
    name: str = "task",
) -> None:
    """Add ``½‖A x − b‖²_W`` to the cost ``½xᵀHx + gᵀx``, in place.

    Raises:
        ConfigurationError: If ``A`` or ``b`` does not fit ``H``; the message
            names the task.
    """
    if A.shape[0] == 0:
        return
    n = H.shape[0]
    if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
        raise ConfigurationError(f"task {name!r} returned A {A.shape}, b {b.shape} for n = {n}")
    WA = A * weight if np.ndim(weight) == 0 else A * np.asarray(weight)[:, None]
    H += A.T @ WA
    g -= WA.T @ b


class Task(abc.ABC):
    """A least-squares term of the QP.

    Attributes:
        name: Name used in logs.
        weight: Scalar or per-row weight.
    """

    name: str = "task"

    def __init__(self, *, weight: float | np.ndarray = 1.0, name: str | None = None) -> None:
        self.weight = check_weight(weight)
        if name is not None:
            self.name = name

    @abc.abstractmethod
    def compute(self, ctx: Context) -> Objective:
        """The task's objective at this tick."""

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """Add this tick's objective to the cost, ``H += AᵀWA``, ``g −= AᵀWb``.

        Called by the formulation instead of :meth:`compute` at every
        assembly: once a tick, and a second time at the first tick, by the
        controller's priming solve (:meth:`~wbc.controller.QPController.reset`).
        A task that advances its own state (a ramp, a gated reference) does so
        in :meth:`after_step`, or once per ``(state, state.tick)``, as
        :class:`~wbc.tasks.ObjectImpedance` does. Overrides must add the same
        sum as the default.
        """
        A, b, w = self.compute(ctx)
        add_objective(H, g, A, b, w, self.name)

    def reset(self, ctx: Context) -> None:  # noqa: B027 - optional hook
        """Called once when the controller starts (e.g. to latch a reference)."""

    def after_step(self, ctx: Context, info: object) -> None:  # noqa: B027 - optional hook
        """Called after each step, on the state measured after it, with the step's
        :class:`~wbc.controller.StepInfo` (e.g. the internal-force task's grip
        reflex reads the pads' F/T there)."""


class AccelerationTask(Task):
    """A task written as ``J q̈ + J̇v = a_des``."""

    @abc.abstractmethod
    def jacobian(self, ctx: Context) -> np.ndarray:
        """Task Jacobian ``J`` on ``q̈``, shape ``(m, nv)``."""

    @abc.abstractmethod
    def drift(self, ctx: Context) -> np.ndarray:
        """``J̇ v``, shape ``(m,)``."""

    @abc.abstractmethod
    def desired_acceleration(self, ctx: Context) -> np.ndarray:
        """``a_des``, shape ``(m,)``."""

    def compute(self, ctx: Context) -> Objective:
        J = self.jacobian(ctx)
        A = np.zeros((J.shape[0], ctx.layout.n))
        A[:, ctx.layout.qdd] = J
        return Objective(A, self.desired_acceleration(ctx) - self.drift(ctx), self.weight)

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        # only the q̈ block: H_qq += JᵀWJ, g_q −= JᵀW(a_des − J̇v)
        J = self.jacobian(ctx)
        r = self.desired_acceleration(ctx) - self.drift(ctx)
        nv = ctx.layout.nv
        if J.ndim != 2 or J.shape[1] != nv or r.shape != (J.shape[0],):
            raise ConfigurationError(
                f"task {self.name!r} returned J {J.shape}, J̇v/a_des {r.shape} for nv = {nv}"
            )
        add_least_squares(H, g, J, r, self._row_weights(J.shape[0]))

    def _row_weights(self, m: int) -> np.ndarray:
        """:attr:`weight` as one weight per row ``(m,)`` (kept while weight and ``m`` hold)."""
        return cached_vector(self, "_weights", self.weight, m)


def cached_vector(owner: object, slot: str, value: float | np.ndarray, m: int) -> np.ndarray:
    """A scalar or ``(m,)`` parameter as an ``(m,)`` vector, cached on ``owner``.

    The vector is kept in ``owner.<slot>`` and rebuilt only when ``value`` is
    another object or ``m`` changes, so a per-tick call costs no allocation.
    """
    cached = getattr(owner, slot, None)
    if cached is None or cached[0] is not value or len(cached[1]) != m:
        v = np.asarray(value, dtype=float)
        cached = (value, np.full(m, float(v)) if v.ndim == 0 else v)
        setattr(owner, slot, cached)
    return cached[1]
