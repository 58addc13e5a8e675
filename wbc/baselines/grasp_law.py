"""The shared part of the analytic grasp baselines (seeds 000 and 002).

:class:`GraspLaw` gives an analytic controller the interface the scenarios
drive (``set_target``, ``set_squeeze``, ``impedance``, ``internal``): an
object reference with its virtual spring (:class:`ObjectReference`, the
interface of :class:`wbc.tasks.ObjectImpedance` without the QP task), a
squeeze setpoint (:class:`SqueezeSetpoint`), the checks of the model and the
grasp, the posture latched at :meth:`GraspLaw.reset`, and the books of an
energy tank that only books (:class:`EnergyBooks`). The laws themselves are
:class:`wbc.baselines.ConstrainedOSC` and
:class:`wbc.baselines.DecentralizedImpedance`.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from wbc.controller import Controller
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.gains import (
    check_damping_ratio,
    check_gain,
    check_period,
    check_rate,
    spatial_stiffness,
)
from wbc.layout import Context
from wbc.model import RobotModel
from wbc.se3 import pose_error_pullback
from wbc.state import State
from wbc.task import check_pose_reference, pose_error


class EnergyBooks(Protocol):
    """What a baseline needs of an energy tank kept only for the books.

    :class:`wbc.constraints.EnergyTank` with ``enabled=False`` fits.
    """

    enabled: bool
    energy: float

    def reset(self, ctx: Context) -> None: ...

    def compute(self, ctx: Context) -> object: ...

    def after_step(self, ctx: Context, info: object) -> None: ...


class ObjectReference:
    """Object-pose reference and virtual spring of the analytic grasp baselines.

    The interface of :class:`wbc.tasks.ObjectImpedance` (``set_target``,
    ``set_stiffness``, ``requested_target``, ``K``, ``D``, ``damping_ratio``)
    without the QP task: the baselines read the reference and compute their own
    law. It also fits the spring protocol of :class:`wbc.constraints.EnergyTank`
    (``potential_energy``, ``power``, ``energy_gradient``, ``energy_gate``), so a
    tank kept for the books can account for the spring's energy.

    Args:
        translational_stiffness: ``K_t`` [N/m], scalar, ``(3,)`` or ``(3, 3)`` SPD.
        rotational_stiffness: ``K_r`` [N·m/rad], scalar, ``(3,)`` or ``(3, 3)`` SPD.

    Keyword Args:
        damping_ratio: Modal damping ratio ``ζ ≥ 0`` [-].
        stiffness_rate: Largest rate [N/m/s, N·m/rad/s, per entry] at which
            :meth:`set_stiffness` moves ``K``; ``inf`` jumps at once. Not gated
            by any tank.
    """

    name = "object_impedance"

    def __init__(
        self,
        translational_stiffness: float | np.ndarray = 1000.0,
        rotational_stiffness: float | np.ndarray = 30.0,
        *,
        damping_ratio: float = 1.0,
        stiffness_rate: float = np.inf,
    ) -> None:
        self.damping_ratio = check_damping_ratio(damping_ratio)
        self.stiffness_rate = check_rate(stiffness_rate, "stiffness_rate")
        self.K = spatial_stiffness(translational_stiffness, rotational_stiffness)
        self.K_target = self.K.copy()
        self.D = np.zeros((6, 6))
        self.target: pin.SE3 | None = None
        self.requested_target: pin.SE3 | None = None
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        self.energy_gate: object = None  # set (to None) by a books-only EnergyTank

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the desired pose, twist ``(6,)`` and twist derivative ``(6,)`` (world frame)."""
        pose, self.target_velocity, self.target_acceleration = check_pose_reference(
            T_world_target, velocity, acceleration
        )
        self.requested_target, self.target = pin.SE3(pose), pin.SE3(pose)

    def set_stiffness(
        self,
        translational: float | np.ndarray | None = None,
        rotational: float | np.ndarray | None = None,
    ) -> None:
        """Request a new stiffness; ``K`` moves toward it at :attr:`stiffness_rate`."""
        spatial_stiffness(translational, rotational, out=self.K_target)

    def reset(self, state: State) -> None:
        """Latch the current object pose as the target if none was set."""
        if self.target is None:
            if state.T_world_object is None:
                raise ConfigurationError("ObjectReference needs a model with an object")
            self.set_target(state.T_world_object)

    def advance(self, dt: float) -> None:
        """Move ``K`` one control period toward the requested stiffness."""
        if np.array_equal(self.K, self.K_target):
            return
        step = self.stiffness_rate * dt
        K = self.K + np.clip(self.K_target - self.K, -step, step)
        self.K = 0.5 * (K + K.T)

    # spring protocol (ctx: anything with a ``state``)

    def error(self, ctx: Any) -> np.ndarray:
        """Object pose error ``e`` ``(6,)`` [m, rad]."""
        state = ctx.state
        if self.target is None:
            self.reset(state)
        assert self.target is not None and state.T_world_object is not None
        return pose_error(state.T_world_object, self.target)

    def error_rate(self, ctx: Any) -> np.ndarray:
        """``ė = ν − ν_d`` ``(6,)`` [m/s, rad/s]."""
        return ctx.state.v_object - self.target_velocity

    def potential_energy(self, ctx: Any) -> float:
        """Energy of the virtual spring ``½ eᵀ K e`` [J]."""
        e = self.error(ctx)
        return 0.5 * float(e @ self.K @ e)

    def power(self, ctx: Any) -> float:
        """Power of the virtual spring ``eᵀ K ė`` [W]."""
        return float(self.error(ctx) @ self.K @ self.error_rate(ctx))

    def energy_gradient(self, ctx: Any) -> np.ndarray:
        """``∂V/∂q = J_oᵀ (∂ė/∂ν)ᵀ K e`` ``(nv,)`` [N, N·m], the target held fixed
        (:func:`wbc.se3.pose_error_pullback`): ``V̇ = (∂V/∂q)ᵀ v``."""
        e = self.error(ctx)
        pulled = np.empty(6)
        pose_error_pullback(e, self.K @ e, pulled)
        return ctx.state.J_object.T @ pulled


class SqueezeSetpoint:
    """Squeeze setpoint ``s_d`` [N] (mean pad normal force), as :class:`wbc.tasks.InternalForce`.

    Args:
        squeeze: Initial setpoint [N], finite and ``≥ 0``.
    """

    name = "internal_force"

    def __init__(self, squeeze: float = 0.0) -> None:
        self.squeeze = squeeze

    @property
    def squeeze(self) -> float:
        """The setpoint ``s_d`` [N]; refused unless finite and ``≥ 0``."""
        return self._squeeze

    @squeeze.setter
    def squeeze(self, value: float) -> None:
        self._squeeze = check_gain("squeeze", value)

    def set_squeeze(self, squeeze: float) -> None:
        """Change the setpoint ``s_d`` [N] (must be finite and >= 0), as
        ``law.squeeze = squeeze`` does."""
        self.squeeze = squeeze

    @property
    def squeeze_target(self) -> float:
        """The squeeze the law is asked for [N]: the setpoint (a baseline has no
        grip reflex), as :attr:`wbc.tasks.InternalForce.squeeze_target`."""
        return self.squeeze


def _check_books(tank: EnergyBooks | None) -> EnergyBooks | None:
    if tank is not None and getattr(tank, "enabled", False):
        raise ConfigurationError(
            "an analytic baseline has no passivity row and cannot gate its springs: "
            "pass an EnergyTank(..., enabled=False), which only keeps the books"
        )
    return tank


class GraspLaw(Controller):
    """Base of the analytic grasp laws: object reference, squeeze setpoint, tank books.

    Gives the scenarios' interface (``set_target``, ``set_squeeze``,
    ``impedance``, ``internal``) to an analytic controller, checks the model and
    the grasp, latches the posture at :meth:`reset` and keeps the books of an
    optional energy tank (``enabled=False``) every step.

    Args:
        robot: A setup with an object and at least ``min_pads`` pads.

    Keyword Args:
        translational_stiffness, rotational_stiffness, damping_ratio: Of the
            object spring (:class:`ObjectReference`).
        squeeze: Initial squeeze setpoint [N].
        posture_stiffness: ``K_n`` of the null-space posture [1/s²].
        posture_damping_ratio: ``ζ_n`` of the posture [-].
        dt: Control period [s].
        tank: A books-only energy tank whose springs include :attr:`spring`.
        fallback_damping: See :class:`~wbc.controller.Controller`.
    """

    #: Fewest pads the law needs.
    min_pads = 1

    def __init__(
        self,
        robot: RobotModel,
        *,
        translational_stiffness: float | np.ndarray = 1000.0,
        rotational_stiffness: float | np.ndarray = 30.0,
        damping_ratio: float = 1.0,
        squeeze: float = 0.0,
        posture_stiffness: float = 25.0,
        posture_damping_ratio: float = 1.0,
        dt: float = 1e-3,
        tank: EnergyBooks | None = None,
        fallback_damping: float = 5.0,
    ) -> None:
        super().__init__(robot, fallback_damping=fallback_damping)
        if not robot.has_object:
            raise ConfigurationError(f"{type(self).__name__} needs a model with an object")
        if len(robot.pads) < self.min_pads:
            raise ConfigurationError(
                f"{type(self).__name__} needs at least {self.min_pads} pads, got {len(robot.pads)}"
            )
        check_period(dt)
        self.impedance = ObjectReference(
            translational_stiffness, rotational_stiffness, damping_ratio=damping_ratio
        )
        self.internal = SqueezeSetpoint(squeeze)
        self.spring: Any = self.impedance
        self.posture_stiffness = check_gain("posture_stiffness", posture_stiffness)
        self.posture_damping_ratio = check_gain("posture_damping_ratio", posture_damping_ratio)
        self.dt = float(dt)
        self.tank = _check_books(tank)
        self._formulation = Formulation()
        self._q0: np.ndarray | None = None

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the object reference (see :meth:`ObjectReference.set_target`)."""
        self.impedance.set_target(T_world_target, velocity, acceleration)

    def set_squeeze(self, squeeze: float) -> None:
        """Set the squeeze setpoint ``s_d`` [N]."""
        self.internal.set_squeeze(squeeze)

    def reset(self, state: State) -> None:
        if len(state.grasp) < self.min_pads:
            raise ConfigurationError(
                f"{type(self).__name__} needs a grasp with {self.min_pads} pads (set_grasp())"
            )
        self.impedance.reset(state)
        self._q0 = state.q_actuated.copy()
        if self.tank is not None:
            self.tank.reset(self._formulation.context(state, self.dt))

    def keep_books(self, state: State) -> None:
        """Let the books-only tank see this tick (call at the end of ``compute``)."""
        if self.tank is not None:
            self.tank.compute(self._formulation.context(state, self.dt))

    def after_step(self, state: State) -> None:
        if self.tank is not None:
            self.tank.after_step(self._formulation.context(state, self.dt), self.info)
