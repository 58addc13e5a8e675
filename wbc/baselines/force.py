r"""Explicit force control of one pad (seed 002, Lynch & Park eq. 11.51/11.54) and its sensor.

The pad force ``F`` is the force the pad applies to the environment
(``F = −f_ext``, with ``f_ext`` the force the environment applies to the pad,
what :class:`ContactForceSensor` measures). With ``F_e = F_d − F``,

.. math::

    \tau = h + J^T \begin{pmatrix}
        F_d + K_{fp} F_e + K_{fi} I - K_v \dot p \\
        K_r e_R - D_r \omega \end{pmatrix} + N^T \tau_0 ,
    \qquad \dot I = F_e \ \text{(gated, clamped)} ,

``J`` the world-aligned pad Jacobian, ``ṗ``, ``ω`` the pad's linear and angular
velocity, ``e_R = log(R_d Rᵀ)`` its orientation error (the orientation is held
by a rotational PD; only the force is force-controlled) and ``N^T τ₀`` a
null-space posture (:class:`~wbc.baselines.PadController`). ``h`` compensates
gravity and Coriolis terms (Pinocchio's, which ignore MuJoCo joint damping).

**In contact** with a stiff surface ``F = k_e d`` (``d`` the depth along the
pressing direction ``n``, apparent mass ``Λ_n``), the loop along ``n`` is

.. math::

    \Lambda_n \ddot d + K_v \dot d + k_e (1 + K_{fp}) d + k_e K_{fi} \textstyle\int d
      = (1 + K_{fp}) F_d + K_{fi} \int F_d ,

so ``F → F_d`` with zero steady error (integral action), and by Routh the loop
is stable iff ``K_{fi} < K_v (1 + K_{fp}) / Λ_n`` — the same structure as the
1-DoF PI example of seed 000 (:mod:`wbc.baselines.interaction_1dof`).

**In free space** ``F = 0``, so ``F_e = F_d`` and, with the integrator frozen,
``Λ_n \dot v = (1 + K_{fp}) F_d + K_{fi} I − K_v v``: the pad approaches the
terminal velocity

.. math::

    v_\infty = \frac{(1 + K_{fp}) F_d + K_{fi} I}{K_v}
    \quad (= F_d / K_v \text{ for } K_{fp} = 0,\ I = 0)

with time constant ``Λ_n / K_v``: the damping term bounds the velocity.
Without anti-windup ``I`` grows like ``F_d t`` and so does the velocity.

**Anti-windup**: the integrator runs only while the pad is in contact (the
measured force along ``n`` exceeds ``contact_threshold``) and ``|K_fi I|`` is
clamped to ``integral_limit`` per axis. In free space ``I`` stays where it was
(bounded), so the pad arrives at ``v_∞`` and re-contact does not release a
wound-up integrator.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.exceptions import ConfigurationError
from wbc.gains import check_gain, check_period, check_vector, gain_matrix
from wbc.linalg import cross
from wbc.model import RobotModel
from wbc.state import State
from wbc.world import MujocoWorld

from .operational_space import PadController

Sensor = Callable[[], np.ndarray]
"""A wrench sensor: returns ``(f, m)`` ``(6,)`` [N, N·m] that the environment
applies to the pad, world-aligned, moment about the pad site."""


class ContactForceSensor:
    """The wrench a surface applies to a pad, from MuJoCo's contact forces.

    Sums ``mujoco.mj_contactForce`` over the contacts between the two geoms
    (MuJoCo's contact frame: first row the normal, from ``geom1`` to ``geom2``;
    the force is the one ``geom1`` applies to ``geom2``).

    Args:
        world: The simulation.
        pad_geom: Name of the pad's geom.
        surface_geom: Name of the surface's geom.

    Keyword Args:
        site: Site about whose origin the moment is taken (default: the pad
            site ``<pad>_pad_site`` if the geom is named ``<pad>_pad``, else the
            pad geom's centre).

    Calling it returns ``(f, m)`` ``(6,)`` [N, N·m], world-aligned: the wrench the
    surface applies to the pad. Zero when they do not touch.
    """

    def __init__(
        self, world: MujocoWorld, pad_geom: str, surface_geom: str, *, site: str | None = None
    ) -> None:
        m = world.model
        self.world = world
        ids = []
        for name in (pad_geom, surface_geom):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
            if gid < 0:
                raise ConfigurationError(f"ContactForceSensor: geom {name!r} not found")
            ids.append(gid)
        self.pad_geom, self.surface_geom = ids
        if site is None and pad_geom.endswith("_pad"):
            candidate = f"{pad_geom}_site"
            if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, candidate) >= 0:
                site = candidate
        self.site = -1
        if site is not None:
            self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
            if self.site < 0:
                raise ConfigurationError(f"ContactForceSensor: site {site!r} not found")
        self._f6 = np.zeros(6)

    def __call__(self) -> np.ndarray:
        m, d = self.world.model, self.world.data
        point = d.site_xpos[self.site] if self.site >= 0 else d.geom_xpos[self.pad_geom]
        force, torque = np.zeros(3), np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == self.pad_geom and c.geom2 == self.surface_geom:
                sign = -1.0  # force of geom1 (pad) on geom2 (surface): negate
            elif c.geom1 == self.surface_geom and c.geom2 == self.pad_geom:
                sign = 1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            frame = c.frame.reshape(3, 3)
            f = sign * (frame.T @ self._f6[:3])
            force += f
            torque += sign * (frame.T @ self._f6[3:]) + cross(c.pos - point, f)
        return np.concatenate([force, torque])


class ForceIntegrator:
    """The integral of the force error with anti-windup (conditional integration + clamp).

    Args:
        n: Number of force axes.
        integral_gain: ``K_fi`` [1/s], ``(n,)`` or scalar.

    Keyword Args:
        anti_windup: Enable the gate and the clamp.
        integral_limit: Largest ``|K_fi I|`` per axis [N].
        contact_threshold: Integrate only while the measured pressing force
            exceeds this [N].
    """

    def __init__(
        self,
        n: int,
        integral_gain: ArrayLike,
        *,
        anti_windup: bool = True,
        integral_limit: float = 20.0,
        contact_threshold: float = 0.5,
    ) -> None:
        self.gain = np.diag(gain_matrix(integral_gain, n, "integral_gain", definite=False)).copy()
        for name, value in (
            ("integral_limit", integral_limit),
            ("contact_threshold", contact_threshold),
        ):
            check_gain(name, value)
        self.anti_windup = bool(anti_windup)
        self.integral_limit = float(integral_limit)
        self.contact_threshold = float(contact_threshold)
        self.value = np.zeros(n)  # I [N·s]

    def reset(self) -> None:
        self.value[:] = 0.0

    def update(self, error: np.ndarray, pressing: float, dt: float) -> np.ndarray:
        """Integrate ``error`` [N] over ``dt``; return ``K_fi I`` [N].

        Args:
            error: Force error ``F_d − F`` ``(n,)`` [N].
            pressing: Measured force along the pressing direction [N] (the gate).
            dt: Control period [s].
        """
        if not self.anti_windup or pressing > self.contact_threshold:
            self.value += dt * error
        if self.anti_windup:
            with np.errstate(divide="ignore"):
                bound = np.where(self.gain > 0, self.integral_limit / self.gain, 0.0)
            np.clip(self.value, -bound, bound, out=self.value)
        return self.gain * self.value


def check_sensed(sensor: Sensor, dt: float) -> tuple[Sensor, float]:
    """The sensor and control period of a force-sensing law, checked."""
    if not callable(sensor):
        raise ConfigurationError(f"sensor must be callable, got {sensor!r}")
    return sensor, check_period(dt)


def _unit(value: ArrayLike, name: str) -> np.ndarray:
    n = check_vector(value, 3, name)
    norm = float(np.linalg.norm(n))
    if norm < 1e-9:
        raise ConfigurationError(f"{name} must be a non-zero 3-vector, got {n.tolist()}")
    return n / norm


class ExplicitForce(PadController):
    """PI force control of one pad with velocity damping and anti-windup (module doc).

    Args:
        robot: The setup.
        pad: Pad name.
        sensor: Wrench sensor (:data:`Sensor`, e.g. :class:`ContactForceSensor`).

    Keyword Args:
        force: ``F_d`` ``(3,)`` [N]: force the pad should apply to the
            environment, world frame.
        force_gain: ``K_fp`` [-], scalar or ``(3,)``.
        integral_gain: ``K_fi`` [1/s], scalar or ``(3,)``.
        damping: ``K_v`` [N·s/m], scalar or ``(3,)``.
        rotational_stiffness: ``K_r`` [N·m/rad] of the orientation hold.
        rotational_damping: ``D_r`` [N·m·s/rad].
        anti_windup, integral_limit, contact_threshold: See :class:`ForceIntegrator`.
        dt: Control period [s].
        target: Pad pose whose orientation is held (default: at :meth:`reset`).
        posture, posture_stiffness, posture_damping, fallback_damping: See
            :class:`~wbc.baselines.PadController`.
    """

    name = "explicit_force"

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        sensor: Sensor,
        *,
        force: ArrayLike,
        force_gain: ArrayLike = 0.0,
        integral_gain: ArrayLike = 10.0,
        damping: ArrayLike = 200.0,
        rotational_stiffness: float = 50.0,
        rotational_damping: float = 5.0,
        anti_windup: bool = True,
        integral_limit: float = 20.0,
        contact_threshold: float = 0.5,
        dt: float = 1e-3,
        target: pin.SE3 | None = None,
        posture: np.ndarray | None = None,
        posture_stiffness: float | np.ndarray = 10.0,
        posture_damping: float | np.ndarray = 2.0,
        fallback_damping: float = 5.0,
    ) -> None:
        super().__init__(
            robot,
            pad,
            target=target,
            posture=posture,
            posture_stiffness=posture_stiffness,
            posture_damping=posture_damping,
            fallback_damping=fallback_damping,
        )
        self.sensor, self.dt = check_sensed(sensor, dt)
        self.force = check_vector(force, 3, "force")
        self.force_gain = gain_matrix(force_gain, 3, "force_gain", definite=False)
        self.damping = gain_matrix(damping, 3, "damping", definite=False)
        self.rotational_stiffness = gain_matrix(
            rotational_stiffness, 3, "rotational_stiffness", definite=False
        )
        self.rotational_damping = gain_matrix(
            rotational_damping, 3, "rotational_damping", definite=False
        )
        self.integrator = ForceIntegrator(
            3,
            integral_gain,
            anti_windup=anti_windup,
            integral_limit=integral_limit,
            contact_threshold=contact_threshold,
        )
        self.measured = np.zeros(3)  # F of the last step [N]

    def set_force(self, force: ArrayLike) -> None:
        """Change ``F_d`` ``(3,)`` [N] (force on the environment, world frame)."""
        self.force = check_vector(force, 3, "force")

    def reset(self, state: State) -> None:
        super().reset(state)
        self.integrator.reset()

    def compute(self, state: State) -> np.ndarray:
        self._ensure_ready(state)
        pad = self.pad_terms(state)
        wrench = np.asarray(self.sensor(), dtype=float)
        F = -wrench[:3]
        self.measured = F
        error = self.force - F
        norm = float(np.linalg.norm(self.force))
        pressing = float(F @ self.force) / norm if norm > 0 else float(np.linalg.norm(F))
        integral = self.integrator.update(error, pressing, self.dt)
        command = np.empty(6)
        command[:3] = (
            self.force + self.force_gain @ error + integral - self.damping @ pad.velocity[:3]
        )
        command[3:] = (
            self.rotational_stiffness @ self.error(pad.T_world_pad)[3:]
            - self.rotational_damping @ pad.velocity[3:]
        )
        tau = pad.J.T @ command + state.h[self._act]
        if self.has_posture:
            tau += self.operational_space_terms(state, pad.J).N.T @ self.posture_torque(state)
        return tau


def terminal_velocity(
    force: float, damping: float, *, force_gain: float = 0.0, integral: float = 0.0
) -> float:
    """Free-space terminal speed ``v_∞ = ((1 + K_fp) F_d + K_fi I) / K_v`` [m/s] (module doc).

    Args:
        force: ``F_d`` [N].
        damping: ``K_v`` [N·s/m], ``> 0``.
        force_gain: ``K_fp`` [-].
        integral: ``K_fi I`` [N] (frozen integrator).
    """
    if not damping > 0:
        raise ConfigurationError(f"damping must be > 0, got {damping!r}")
    return ((1.0 + force_gain) * force + integral) / damping
