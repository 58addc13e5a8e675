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
from .jit import kernel, warm_up, warms
from .linalg import matmul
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


def has_pad_sensors(robot: RobotModel) -> bool:
    """Whether every pad of ``robot.pads`` has its F/T sensor pair in the MJCF
    (``NAME_pad_force``, ``NAME_pad_torque``; at least one pad)."""
    m = robot.mj_model
    return bool(robot.pads) and all(
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{pad.name}_pad_{kind}") >= 0
        for pad in robot.pads
        for kind in ("force", "torque")
    )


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

    Call :meth:`update` on the tick's state (it differentiates the pads'
    twists); it returns the wrenches of the grasp contacts. The grip reflex,
    the force feedback and the monitor all read them: a second call on the
    same state and tick returns the first call's (read-only) array.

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
        self._constants = np.array(
            [
                np.concatenate([[i.mass], i.com, i.inertia.ravel(), i.R_sensor.ravel(), i.p_sensor])
                for i in self.inertials
            ]
        ).reshape(-1, 25)
        self._grasp: tuple = ()
        self._slots = np.zeros(0, dtype=np.int64)
        self._all_pads = np.arange(len(robot.pads), dtype=np.int64)
        self.reset()
        warm_up()

    def reset(self) -> None:
        """Forget the pads' last twists and accelerations (a new run)."""
        P = len(self.robot.pads)
        self._t = math.nan
        self._twist = np.zeros((P, 6))
        self._acceleration = np.zeros((P, 6))
        self._last: tuple[State, int, np.ndarray] | None = None  # (state, tick, wrenches)

    @property
    def accelerations(self) -> np.ndarray:
        """Filtered world-aligned pad site accelerations ``(P, 6)`` ``(p̈, ω̇)`` [m/s², rad/s²]."""
        return self._acceleration

    def update(self, state: State) -> np.ndarray:
        """The wrench each grasp contact's pad applies to the object, ``(k, 6)`` [N, N·m].

        In the grasp contact frames, about their origins, force first
        (``state.grasp`` order); from ``state.pad_wrenches`` (raw) and the
        pads' kinematics of ``state``. One compiled call (:func:`pad_wrenches`).

        Raises:
            ConfigurationError: If ``state.pad_wrenches`` is not ``(P, 6)``.
        """
        last = self._last
        if last is not None and last[0] is state and last[1] == state.tick:
            return last[2]
        if state.grasp is not self._grasp:
            self._grasp = state.grasp
            self._slots = np.array([self._index[c.pad.name] for c in state.grasp], dtype=np.int64)
        out = self._compensate(state, state.T_world_contacts, self._slots)
        out.flags.writeable = False
        self._last = (state, state.tick, out)
        return out

    def pads(self, state: State) -> np.ndarray:
        """The wrench each pad applies to what it touches, ``(P, 6)`` [N, N·m].

        Every pad (``robot.pads`` order), in or out of the grasp, in its pad
        site's frame about the site: what a guarded approach reads to feel a
        touch (:class:`wbc.contact_sensing.ContactDetector`), before a grasp
        has contact frames. A second call in the same tick as :meth:`update`
        reuses that tick's accelerations.

        Raises:
            ConfigurationError: If ``state.pad_wrenches`` is not ``(P, 6)``.
        """
        return self._compensate(state, state.pad_arrays[0], self._all_pads)

    def _compensate(self, state: State, T_frames: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """:func:`pad_wrenches` of the pads ``slots`` into the frames ``T_frames`` ``(k, 4, 4)``."""
        P = len(self.robot.pads)
        raw = state.pad_wrenches
        if raw.shape != (P, 6):
            raise ConfigurationError(
                f"pad F/T readings have shape {raw.shape}, expected ({P}, 6): the world "
                "must measure every pad's wrench (State.update(..., pad_wrenches=...))"
            )
        dt = state.t - self._t
        if dt != 0.0:
            self._t = state.t
        T_pad, _, v_pad, _ = state.pad_arrays
        out = np.empty((len(slots), 6))
        pad_wrenches(
            np.ascontiguousarray(raw, dtype=np.float64),
            T_pad,
            v_pad,
            np.ascontiguousarray(T_frames),
            slots,
            self._constants,
            self._twist,
            self._acceleration,
            -1.0 if math.isnan(dt) else max(dt, 0.0),
            self.acceleration_filter,
            self.gravity,
            out,
        )
        return out


# ---------------------------------------------------------------- kernels


@kernel
def pad_wrenches(
    raw: np.ndarray,
    T_pad: np.ndarray,
    v_pad: np.ndarray,
    T_contact: np.ndarray,
    slots: np.ndarray,
    constants: np.ndarray,
    twist: np.ndarray,
    acceleration: np.ndarray,
    dt: float,
    filter_time: float,
    gravity: np.ndarray,
    out: np.ndarray,
) -> None:
    """The compensation of :class:`PadLoadCompensation` (module docstring), in place.

    Args:
        raw: Raw F/T readings per pad ``(P, 6)`` (sensor frames).
        T_pad: World poses of the pad sites ``(P, 4, 4)``.
        v_pad: LOCAL twists of the pad sites ``(P, 6)``.
        T_contact: World poses of the frames to express the wrenches in ``(k, 4, 4)``
            (the grasp contact frames, or the pad sites).
        slots: Pad index of each contact ``(k,)``.
        constants: Per pad ``(P, 25)``: mass, com (3), inertia (9, row-major),
            sensor rotation (9) and origin (3), in the pad site frame.
        twist: Last world-aligned twists ``(P, 6)``; updated when ``dt > 0``.
        acceleration: Filtered accelerations ``(P, 6)``; updated when ``dt > 0``.
        dt: Time since the last call [s] (0: keep the accelerations).
        filter_time: Low-pass time constant [s].
        gravity: ``(3,)`` [m/s²].
        out: Written with the wrenches ``(k, 6)`` in the contact frames.
    """
    P = raw.shape[0]
    blend = dt / (filter_time + dt) if dt > 0.0 else 0.0
    for i in range(P):
        for c in range(3):
            lin = T_pad[i, c, 0] * v_pad[i, 0] + T_pad[i, c, 1] * v_pad[i, 1]
            lin += T_pad[i, c, 2] * v_pad[i, 2]
            ang = T_pad[i, c, 0] * v_pad[i, 3] + T_pad[i, c, 1] * v_pad[i, 4]
            ang += T_pad[i, c, 2] * v_pad[i, 5]
            if dt > 0.0:
                acceleration[i, c] += blend * ((lin - twist[i, c]) / dt - acceleration[i, c])
                acceleration[i, 3 + c] += blend * (
                    (ang - twist[i, 3 + c]) / dt - acceleration[i, 3 + c]
                )
            if dt != 0.0:  # dt < 0: the first call, which only records the twists
                twist[i, c] = lin
                twist[i, 3 + c] = ang
    # element by element, no array expressions: each one costs Numba a tenth of a
    # second or so of compile time on a fresh machine
    R, inertia_local, R_s = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    load, p_s, force = np.empty(3), np.empty(3), np.empty(3)
    moment, lever, arm = np.empty(3), np.empty(3), np.empty(3)
    for k in range(out.shape[0]):
        i = slots[k]
        cst = constants[i]
        for a in range(3):
            for b in range(3):
                R[a, b] = T_pad[i, a, b]
                inertia_local[a, b] = cst[4 + 3 * a + b]
        inertia = matmul(matmul(R, inertia_local), R.T)  # R I Rᵀ
        omega = twist[i, 3:]
        domega = acceleration[i, 3:]
        r = _rotate(R, cst[1:4])
        tangential = _cross(domega, r)
        centripetal = _cross(omega, _cross(omega, r))
        for c in range(3):  # m (a_com − g)
            a_com = acceleration[i, c] + tangential[c] + centripetal[c]
            load[c] = cst[0] * (a_com - gravity[c])
        for a in range(3):
            for b in range(3):
                R_s[a, b] = R[a, 0] * cst[13 + b] + R[a, 1] * cst[16 + b] + R[a, 2] * cst[19 + b]
        origin = _rotate(R, cst[22:25])
        f_s = _rotate(R_s, raw[i, :3])
        m_s = _rotate(R_s, raw[i, 3:])
        spin = _rotate(inertia, domega)
        gyro = _cross(omega, _rotate(inertia, omega))
        for c in range(3):
            p_s[c] = T_pad[i, c, 3] + origin[c]
            force[c] = f_s[c] - load[c]
            moment[c] = m_s[c] - spin[c] - gyro[c]
            lever[c] = T_pad[i, c, 3] + r[c] - p_s[c]
        torque = _cross(lever, load)
        for c in range(3):
            moment[c] -= torque[c]
            arm[c] = p_s[c] - T_contact[k, c, 3]
        torque = _cross(arm, force)
        for c in range(3):
            moment[c] += torque[c]
        for c in range(3):  # R_cᵀ (force, moment)
            out[k, c] = 0.0
            out[k, 3 + c] = 0.0
            for a in range(3):
                out[k, c] += T_contact[k, a, c] * force[a]
                out[k, 3 + c] += T_contact[k, a, c] * moment[a]


@kernel
def _rotate(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``R x`` of a 3 × 3 ``R`` and a 3-vector."""
    out = np.empty(3)
    for a in range(3):
        out[a] = R[a, 0] * x[0] + R[a, 1] * x[1] + R[a, 2] * x[2]
    return out


@kernel
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` of 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@warms
def _warm_up() -> None:
    T = np.eye(4)[None].copy()
    z6 = np.zeros((1, 6))
    constants = np.zeros((1, 25))
    pad_wrenches(z6.copy(), T, z6.copy(), T.copy(), np.zeros(1, dtype=np.int64), constants,
                 z6.copy(), z6.copy(), 1e-3, 0.0, np.zeros(3), z6.copy())  # fmt: skip
