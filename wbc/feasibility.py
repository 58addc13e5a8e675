r"""Whether a grasp can do what it is asked, checked before the run.

A request (a payload, a motion, a turn) is judged on samples of its planned
object motion, from the rigid-body model alone:

* **the wrench the object needs** (Newton–Euler about its centre of mass,
  object frame ``O``, :func:`object_wrench`):

  .. math::

      w_O = \begin{bmatrix} m R^T(\ddot p - g) - f_{ext,O} \\
            I \dot ω + ω × I ω - τ_{ext,O} \end{bmatrix};

* **the squeeze that carries it** (:func:`required_squeeze`): the pads'
  wrenches are the least-norm share ``λ₀ = G⁺ w_O`` of the grasp map
  (``w_O = G λ``, :mod:`wbc.grasp`) plus a squeeze ``s`` along every pad's
  normal, an internal wrench when the pads face each other. Each contact's
  cone rows ``U λ_i ≤ 0`` (:mod:`wbc.wrench_cone`) are linear in ``s``, and
  each row's ``f_z`` coefficient ``U_{r,z}`` is negative (pressing harder is
  always admissible), so the smallest squeeze is

  .. math::

      s_{\min} = \max_{k,\,i,\,r}\; \frac{U_r\, λ_{0,i}(t_k)}{-U_{r,z}};

* **the static torques** (:func:`static_torques`) that hold it there, with
  every pad's wrench ``λ_i`` mapped through its LOCAL Jacobian:
  ``τ = g_a(q) + Σ_i J_{pad,i}^T λ_i`` (the wrench on the pad is
  ``−λ_i``; the arms' inertial torques are left to the caller's margin).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .model import RobotModel

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s²] world


def object_wrench(
    mass: float,
    inertia: np.ndarray,
    R_world_object: np.ndarray,
    angular_velocity: np.ndarray,
    acceleration: np.ndarray,
    external: np.ndarray,
    *,
    lever: np.ndarray | None = None,
) -> np.ndarray:
    """Wrench ``(6,)`` [N, N·m] the pads must apply to the object, in its frame
    about its origin (module docstring; with a centre of mass ``c`` off the
    origin the moment gains ``c × f``, and ``p̈`` is taken as the centre's).

    Args:
        mass: Object mass [kg].
        inertia: Rotational inertia about the centre of mass, object frame ``(3, 3)`` [kg·m²].
        R_world_object: Object orientation ``(3, 3)``.
        angular_velocity: ``ω`` in the world ``(3,)`` [rad/s].
        acceleration: ``(p̈, ω̇)`` in the world ``(6,)`` [m/s², rad/s²].
        external: Other wrench on the object ``(6,)`` [N, N·m], world, about its centre.
        lever: Centre of mass in the object frame ``(3,)`` [m] (default: the origin).
    """
    R = np.asarray(R_world_object)
    omega = R.T @ angular_velocity
    force = mass * (R.T @ (acceleration[:3] - GRAVITY)) - R.T @ external[:3]
    moment = inertia @ (R.T @ acceleration[3:]) + np.cross(omega, inertia @ omega)
    moment = moment - R.T @ external[3:]
    if lever is not None:
        moment = moment + np.cross(lever, force)
    return np.concatenate([force, moment])


class Squeeze(NamedTuple):
    """Smallest squeeze of :func:`required_squeeze` and where it binds.

    Attributes:
        force: ``s_min`` [N] per pad (``-inf`` without samples).
        sample: Index of the binding wrench sample.
        contact: Index of the binding contact.
    """

    force: float
    sample: int
    contact: int


def required_squeeze(G: np.ndarray, wrenches: np.ndarray, cones: list[np.ndarray]) -> Squeeze:
    """Smallest squeeze [N] per pad that keeps every contact in its cone (module docstring).

    Args:
        G: Grasp map ``(6, 6k)`` in the frame of ``wrenches``.
        wrenches: Object wrench samples ``(n, 6)`` [N, N·m].
        cones: Each contact's cone rows ``U_i`` ``(r_i, 6)`` (contact frame).

    Raises:
        ConfigurationError: If a cone has a row with ``f_z`` coefficient ≥ 0,
            which no squeeze can satisfy.
    """
    k = len(cones)
    if G.shape != (6, 6 * k):
        raise ConfigurationError(f"grasp map has shape {G.shape}, expected (6, {6 * k})")
    lam = (np.linalg.pinv(G) @ np.atleast_2d(wrenches).T).T.reshape(-1, k, 6)  # (n, k, 6)
    best = Squeeze(-np.inf, 0, 0)
    for i, U in enumerate(cones):
        fz = U[:, 2]
        if np.any(fz >= 0):
            raise ConfigurationError(
                f"cone of contact {i} has a row whose f_z coefficient is >= 0: no squeeze "
                "satisfies it"
            )
        need = (lam[:, i] @ U.T) / -fz  # (n, r)
        if need.size and need.max() > best.force:
            sample = int(np.unravel_index(np.argmax(need), need.shape)[0])
            best = Squeeze(float(need.max()), sample, i)
    return best


def static_torques(
    robot: RobotModel, q: np.ndarray, frames: list[int], wrenches: np.ndarray
) -> np.ndarray:
    """Actuator torques ``(na,)`` [N·m] that hold the arms at ``q`` against gravity
    while pad ``frames[i]`` applies ``wrenches[i]`` (its LOCAL frame, ``(k, 6)``) to the object.

    ``τ = g_a(q) + Σ_i J_iᵀ λ_i`` with ``J_i`` the LOCAL Jacobian of the pad
    frame, in actuator order (the object's weight enters through ``λ``).
    """
    model = robot.model
    data = model.createData()
    tau = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for frame, wrench in zip(frames, wrenches, strict=True):
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL)
        tau += J.T @ wrench
    return tau[robot.actuated_v]
