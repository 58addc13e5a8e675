r"""Stiffness (compliance) control against a surface (Salisbury 1980; seeds 001, 002).

A Cartesian PD with gravity compensation, no inertia shaping and no force
feedback, whose set point lies a commanded depth ``Δx`` past the surface:

.. math::

    \tau = J^T \big(K_p (x_d - x) - K_d \dot x\big) + g(q), \qquad
    x_d = x_c - \Delta x\, n,

with ``x_c`` the pad pose touching the surface at zero force and ``n`` the
surface's outward normal. The contact force is regulated only through the
stiffness: against an environment of stiffness ``k_e`` the pad settles at a
penetration ``r`` with ``k_p (Δx − r) = k_e r``, so the normal force is

.. math::

    f = \frac{k_p k_e}{k_p + k_e} \Delta x \qquad (\to k_p \Delta x
    \text{ for } k_e \gg k_p),

the two springs in series (seed 002, "Why Position Control Fails on
Contact"). The law is :class:`~wbc.baselines.impedance.CartesianImpedance`
with that set point.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.exceptions import ConfigurationError
from wbc.gains import check_vector
from wbc.model import RobotModel

from .impedance import CartesianImpedance

__all__ = ["StiffnessControl"]


class StiffnessControl(CartesianImpedance):
    r"""Cartesian stiffness control pressing a pad into a surface (seeds 001, 002).

    .. math::

        \tau = J^T \big(K_p e - K_d \dot x\big) + g(q) + N^T \tau_0, \qquad
        e = \begin{pmatrix} p_c - \Delta x\, n - p \\ \log(R_c R^T) \end{pmatrix}

    Args:
        robot: The setup.
        pad: Pad name.

    Keyword Args:
        stiffness: ``K_p`` [N/m, N·m/rad], scalar, ``(6,)`` or ``(6, 6)``, PSD,
            world frame.
        contact: Pad pose ``(R_c, p_c)`` touching the surface at zero force.
        penetration: Commanded depth ``Δx`` past the surface [m] (negative:
            hover above it).
        normal: Outward surface normal ``n`` ``(3,)`` in the world (default:
            ``−z`` of the contact pose, the pad's ``z`` pointing into the surface).
        damping_ratio, damping, posture, posture_stiffness, posture_damping,
        null_space_torque, fallback_damping, clip_tolerance: See
            :class:`~wbc.baselines.impedance.CartesianImpedance`.

    Raises:
        ConfigurationError: If the pad is unknown, a gain is invalid, the
            contact is not an SE3, the normal is zero or the penetration not finite.
    """

    name = "stiffness"

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        *,
        stiffness: ArrayLike,
        contact: pin.SE3,
        penetration: float = 0.0,
        normal: ArrayLike | None = None,
        damping_ratio: float | None = None,
        damping: ArrayLike | None = None,
        posture: ArrayLike | None = None,
        posture_stiffness: ArrayLike = 10.0,
        posture_damping: ArrayLike = 2.0,
        null_space_torque: ArrayLike | None = None,
        fallback_damping: float = 5.0,
        clip_tolerance: float = 1e-3,
    ) -> None:
        if not isinstance(contact, pin.SE3):
            raise ConfigurationError(
                f"contact must be a pinocchio.SE3, got {type(contact).__name__}"
            )
        n = -contact.rotation[:, 2] if normal is None else check_vector(normal, 3, "normal")
        norm = float(np.linalg.norm(n))
        if norm < 1e-9:
            raise ConfigurationError(f"normal must be a non-zero vector, got {normal!r}")
        self.contact = contact.copy()
        self.normal = n / norm
        self.penetration = 0.0
        super().__init__(
            robot,
            pad,
            stiffness=stiffness,
            damping_ratio=damping_ratio,
            damping=damping,
            target=self._set_point(self._check_penetration(penetration)),
            posture=posture,
            posture_stiffness=posture_stiffness,
            posture_damping=posture_damping,
            null_space_torque=null_space_torque,
            fallback_damping=fallback_damping,
            clip_tolerance=clip_tolerance,
        )
        self.penetration = float(penetration)

    @staticmethod
    def _check_penetration(penetration: float) -> float:
        if not isinstance(penetration, (int, float, np.floating)) or not np.isfinite(penetration):
            raise ConfigurationError(f"penetration must be a finite number, got {penetration!r}")
        return float(penetration)

    def _set_point(self, penetration: float) -> pin.SE3:
        return pin.SE3(
            self.contact.rotation.copy(), self.contact.translation - penetration * self.normal
        )

    def set_penetration(self, penetration: float) -> None:
        """Command a new depth ``Δx`` [m] past the surface."""
        self.penetration = self._check_penetration(penetration)
        self.set_target(self._set_point(self.penetration))

    @property
    def normal_stiffness(self) -> float:
        """``k_p = nᵀ K_p n`` [N/m], the stiffness along the normal."""
        n = self.normal
        return float(n @ self.stiffness[:3, :3] @ n)

    def expected_force(self, environment_stiffness: float) -> float:
        """``f = k_p k_e / (k_p + k_e) Δx`` [N] against a surface of stiffness ``k_e`` [N/m].

        ``k_e = inf`` gives the rigid-surface limit ``k_p Δx``.
        """
        k_e = float(environment_stiffness)
        if not k_e > 0:
            raise ConfigurationError(
                f"environment_stiffness must be > 0, got {environment_stiffness!r}"
            )
        k_p = self.normal_stiffness
        series = k_p if np.isinf(k_e) else k_p * k_e / (k_p + k_e)
        return series * max(self.penetration, 0.0)
