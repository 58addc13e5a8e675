r"""The wrench a pad applies to the object, from its force–torque sensor's raw reading.

A six-axis sensor between flange and pad measures the wrench its parent (the
flange) exerts on the pad, ``w_s = (f_s, m_s)`` in the sensor frame ``S``
about its origin (MuJoCo's ``force``/``torque`` sensors; a robot's F/T
sensor after its bias is removed). The pad is a rigid body of mass ``m``,
centre of mass ``c`` and rotational inertia ``I_c`` (about ``c``); Newton–Euler
on it, with ``w`` the wrench the pad applies to the object, gives

.. math::

    f &= f_s - m\,(a_c - g_0), \\
    m_{@S} &= m_s - \big(I_c\,\dot\omega + \omega \times I_c\,\omega
              + (c - p_S) \times m\,(a_c - g_0)\big),

in world axes (``g_0`` the gravity vector, ``a_c = p̈ + ω̇ × r + ω × (ω × r)``
the acceleration of the centre of mass at ``r = c − p`` from the pad site
``p``). The wrench is then moved to the origin of the grasp contact frame
``C`` and expressed in it (the convention of the QP's ``λ``):

.. math::

    f_C = R_C^T f, \qquad m_C = R_C^T \big(m_{@S} + (p_S - p_C) \times f\big).

The pad's twist ``(ṗ, ω)`` is the measured kinematics of the tick (from the
joints); its acceleration is the finite difference of consecutive twists,
low-passed with time constant :attr:`PadLoadCompensation.acceleration_filter`
(joint-velocity noise differentiated at 1 kHz would otherwise reach the
wrench). For the 0.1 kg pads of ``dual_panda.xml`` the weight (0.98 N) is
what matters while holding; the inertial part is below 0.05 N for pad
accelerations under 0.5 m/s².

The pad's inertial parameters and the sensor's placement in the pad site's
frame are read once from the MJCF (the sensor site's body and the bodies
welded below it; all welded to the pad site's body).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .exceptions import ConfigurationError
from .model import RobotModel
from .state import State


@dataclass(frozen=True)
class PadInertial:
    """What a pad's F/T sensor carries, in the pad site's frame ``P``.

    Attributes:
        mass: Mass below the sensor [kg].
        com: Its centre of mass ``(3,)`` [m].
        inertia: Its rotational inertia about ``com`` ``(3, 3)`` [kg·m²].
        R_sensor: Orientation of the sensor frame ``(3, 3)``.
        p_sensor: Origin of the sensor frame ``(3,)`` [m].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    R_sensor: np.ndarray
    p_sensor: np.ndarray


def pad_inertials(robot: RobotModel) -> list[PadInertial]:
    """The :class:`PadInertial` of each pad of ``robot.pads``, from its MuJoCo model.

    The sensor of pad ``NAME`` is the MJCF force sensor ``NAME_pad_force``
    (its torque sensor ``NAME_pad_torque`` must sit on the same site).

    Raises:
        ConfigurationError: If a pad has no F/T sensor pair on one site, or
            its sensor's body is not welded to the pad site's body.
    """
    m = robot.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    out = []
    for pad in robot.pads:
        ids = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{pad.name}_pad_{kind}")
            for kind in ("force", "torque")
        ]
        if min(ids) < 0:
            raise ConfigurationError(
                f"pad {pad.name!r} has no force-torque sensor pair "
                f"({pad.name}_pad_force, {pad.name}_pad_torque) in the MJCF"
            )
        sites = [int(m.sensor_objid[i]) for i in ids]
        if sites[0] != sites[1]:
            raise ConfigurationError(
                f"pad {pad.name!r}: its force and torque sensors sit on different sites "
                f"({m.site(sites[0]).name!r}, {m.site(sites[1]).name!r}); put both on one"
            )
        sensor_site = sites[0]
        pad_site = m.site(pad.site).id
        body = int(m.site_bodyid[sensor_site])
        # the sensor's body and its descendants must be welded to the pad site's body
        chain = body
        while chain != int(m.site_bodyid[pad_site]):
            if m.body_jntnum[chain] != 0 or chain == 0:
                raise ConfigurationError(
                    f"pad {pad.name!r}: the sensor body {m.body(body).name!r} is not welded "
                    f"to the pad site's body {m.body(int(m.site_bodyid[pad_site])).name!r}"
                )
            chain = int(m.body_parentid[chain])
        below = [b for b in range(m.nbody) if _is_below(m, b, body)]
        if any(m.body_jntnum[b] for b in below):
            raise ConfigurationError(
                f"pad {pad.name!r}: a body below its sensor has joints; the sensor "
                "must carry one rigid body"
            )
        R_p = d.site_xmat[pad_site].reshape(3, 3)
        p_p = d.site_xpos[pad_site]
        mass = float(sum(m.body_mass[b] for b in below))
        com_world = sum(m.body_mass[b] * d.xipos[b] for b in below) / max(mass, 1e-300)
        inertia = np.zeros((3, 3))
        for b in below:
            R_i = d.ximat[b].reshape(3, 3)
            r = d.xipos[b] - com_world
            inertia += R_i @ np.diag(m.body_inertia[b]) @ R_i.T
            inertia += m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
        out.append(
            PadInertial(
                mass=mass,
                com=R_p.T @ (com_world - p_p),
                inertia=R_p.T @ inertia @ R_p,
                R_sensor=R_p.T @ d.site_xmat[sensor_site].reshape(3, 3),
                p_sensor=R_p.T @ (d.site_xpos[sensor_site] - p_p),
            )
        )
    return out


def _is_below(m: mujoco.MjModel, b: int, root: int) -> bool:
    """Whether body ``b`` is ``root`` or one of its descendants."""
    while b > 0:
        if b == root:
            return True
        b = int(m.body_parentid[b])
    return root == 0


class PadLoadCompensation:
    """Raw pad F/T readings to the wrenches the pads apply to the object (module docstring).

    Call :meth:`update` once per tick on the tick's state (it differentiates
    the pads' twists); it returns the wrenches of the grasp contacts.

    Args:
        robot: The setup; its MJCF fits every pad with an F/T sensor.

    Keyword Args:
        gravity: Gravity vector ``(3,)`` [m/s²] (default: the MuJoCo model's).
        acceleration_filter: Time constant ``T_a ≥ 0`` [s] of the first-order
            low-pass on the pads' finite-difference accelerations (0: none).

    Attributes:
        acceleration_filter: ``T_a`` [s], range ``[0, 1]``.
        inertials: The pads' :class:`PadInertial`, ``robot.pads`` order.

    Raises:
        ConfigurationError: If a pad lacks its sensor, or ``acceleration_filter``
            is outside ``[0, 1]`` s.
    """

    def __init__(
        self,
        robot: RobotModel,
        *,
        gravity: np.ndarray | None = None,
        acceleration_filter: float = 0.005,
    ) -> None:
        if not (math.isfinite(acceleration_filter) and 0.0 <= acceleration_filter <= 1.0):
            raise ConfigurationError(
                f"acceleration_filter = {acceleration_filter!r} s is outside [0, 1] s"
            )
        self.robot = robot
        self.inertials = pad_inertials(robot)
        self.gravity = np.array(robot.mj_model.opt.gravity if gravity is None else gravity, float)
        self.acceleration_filter = float(acceleration_filter)
        self._index = {p.name: i for i, p in enumerate(robot.pads)}
        self.reset()

    def reset(self) -> None:
        """Forget the pads' last twists and accelerations (a new run)."""
        P = len(self.robot.pads)
        self._t = math.nan
        self._twist = np.zeros((P, 6))
        self._acceleration = np.zeros((P, 6))

    @property
    def accelerations(self) -> np.ndarray:
        """Filtered world-aligned pad site accelerations ``(P, 6)`` ``(p̈, ω̇)`` [m/s², rad/s²]."""
        return self._acceleration

    def update(self, state: State) -> np.ndarray:
        """The wrench each grasp contact's pad applies to the object, ``(k, 6)`` [N, N·m].

        In the grasp contact frames, about their origins, force first
        (``state.grasp`` order); from ``state.pad_wrenches`` (raw) and the
        pads' kinematics of ``state``.

        Raises:
            ConfigurationError: If ``state.pad_wrenches`` is not ``(P, 6)``.
        """
        P = len(self.robot.pads)
        raw = state.pad_wrenches
        if raw.shape != (P, 6):
            raise ConfigurationError(
                f"pad F/T readings have shape {raw.shape}, expected ({P}, 6): the world "
                "must measure every pad's wrench (State.update(..., pad_wrenches=...))"
            )
        twists = np.array([state.pad_kinematics(i).velocity for i in range(P)])
        dt = state.t - self._t
        if dt > 0.0:  # not the first tick, nor a repeated one
            finite_difference = (twists - self._twist) / dt
            blend = dt / (self.acceleration_filter + dt)
            self._acceleration += blend * (finite_difference - self._acceleration)
        if dt != 0.0:
            self._t = state.t
            self._twist = twists
        out = np.empty((len(state.grasp), 6))
        for k, contact in enumerate(state.grasp):
            i = self._index[contact.pad.name]
            out[k] = self._contact_wrench(
                state, i, raw[i], twists[i], self._acceleration[i], contact.pad.name, k
            )
        return out

    def _contact_wrench(
        self,
        state: State,
        i: int,
        raw: np.ndarray,
        twist: np.ndarray,
        acceleration: np.ndarray,
        name: str,
        k: int,
    ) -> np.ndarray:
        """Pad ``i``'s wrench on the object in contact ``k``'s frame (module docstring)."""
        pad = self.inertials[i]
        T_pad = state.T_world_pad[i]
        R, p = T_pad.rotation, T_pad.translation
        omega, dp_dot, domega = twist[3:], acceleration[:3], acceleration[3:]
        r = R @ pad.com
        a_com = dp_dot + np.cross(domega, r) + np.cross(omega, np.cross(omega, r))
        inertia = R @ pad.inertia @ R.T
        load_force = pad.mass * (a_com - self.gravity)
        R_s = R @ pad.R_sensor
        p_s = p + R @ pad.p_sensor
        force = R_s @ raw[:3] - load_force
        moment = (
            R_s @ raw[3:]
            - inertia @ domega
            - np.cross(omega, inertia @ omega)
            - np.cross(p + r - p_s, load_force)
        )
        T_c = state.contacts[k].T_world_contact
        R_c, p_c = T_c.rotation, T_c.translation
        return np.concatenate([R_c.T @ force, R_c.T @ (moment + np.cross(p_s - p_c, force))])
