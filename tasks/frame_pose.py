r"""Pose of a pad (hand) frame, for scenes where the hand moves freely.

The task asks for the pad's twist derivative in the ``LOCAL_WORLD_ALIGNED``
frame (origin at the pad site, axes of the world): the classical linear
acceleration of the site origin and the angular acceleration, both in world
coordinates,

.. math::

    \begin{pmatrix} \ddot p \\ \dot\omega \end{pmatrix}_{des}
        = a_d - K e - D \dot e, \qquad
    e = \begin{pmatrix} p - p_d \\ \log(R R_d^T) \end{pmatrix}, \quad
    \dot e = \begin{pmatrix} \dot p - \dot p_d \\ \omega - \omega_d \end{pmatrix},
    \quad D = 2 \zeta \sqrt{K},

with unit-inertia gains (``K`` [1/s²] per axis, no inertia shaping: the
pad's acceleration itself is prescribed, as in mink's and pink's frame tasks
written at the acceleration level).

With ``ν = (v, ω)`` the ``LOCAL`` twist of the site (:attr:`wbc.state.State.v_pad`),
``R`` its orientation and ``(a_v, a_ω)`` its ``LOCAL`` spatial acceleration at
``q̈ = 0`` (:attr:`wbc.state.State.a_pad_drift`),

.. math::

    J = \begin{pmatrix} R & 0 \\ 0 & R \end{pmatrix} J_{local}, \qquad
    \dot J v = \begin{pmatrix} R (a_v + \omega \times v) \\ R\, a_\omega \end{pmatrix},

because ``p̈ = d/dt (R v) = R (v̇ + ω × v)`` and ``d/dt (R ω) = R ω̇``
(the spatial acceleration's linear part ``v̇`` is not the classical one).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.exceptions import ConfigurationError
from wbc.gains import check_damping_ratio
from wbc.jit import kernel, used
from wbc.layout import Context
from wbc.linalg import add_least_squares
from wbc.model import RobotModel
from wbc.se3 import pose_error as pose_error_kernel
from wbc.task import AccelerationTask, check_pose_reference, pose_error


def _gain(value: float | np.ndarray, name: str) -> np.ndarray:
    """A scalar or per-axis ``(6,)`` non-negative gain, as ``(6,)``."""
    k = np.asarray(value, dtype=float)
    if k.ndim == 0:
        k = np.full(6, float(k))
    if k.shape != (6,):
        raise ConfigurationError(f"{name} must be a scalar or shape (6,), got shape {k.shape}")
    if not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ConfigurationError(f"{name} must be finite and >= 0, got {k.tolist()}")
    return k


class PadPose(AccelerationTask):
    """Pose of one pad site, world-aligned (translation of the site origin, rotation).

    Args:
        pad: Pad name (:attr:`wbc.model.Pad.name`, e.g. ``"hand"``).

    Keyword Args:
        stiffness: ``K`` [1/s²] (acceleration per unit error), scalar or per
            axis ``(6,)`` ordered ``(x, y, z, rx, ry, rz)``.
        damping_ratio: ``ζ ≥ 0`` [-], ``D = 2 ζ √K`` [1/s].
        weight: Task weight, scalar or ``(6,)``.

    Raises:
        ConfigurationError: On a bad gain or weight; at :meth:`reset` (or the
            first tick) if the model has no pad called ``pad``.
    """

    name = "pad_pose"

    def __init__(
        self,
        pad: str,
        *,
        stiffness: float | np.ndarray = 100.0,
        damping_ratio: float = 1.0,
        weight: float | np.ndarray = 1.0,
    ) -> None:
        if not isinstance(pad, str) or not pad:
            raise ConfigurationError(f"pad must be a non-empty pad name, got {pad!r}")
        super().__init__(weight=weight, name=f"pad_pose_{pad}")
        used(_warm_up)  # its kernel, for this process's warm-ups (wbc.jit)
        if np.ndim(self.weight) and np.shape(self.weight) != (6,):
            raise ConfigurationError(
                f"weight must be a scalar or shape (6,), got shape {np.shape(self.weight)}"
            )
        self.damping_ratio = check_damping_ratio(damping_ratio)
        self.pad = pad
        self.stiffness = _gain(stiffness, "stiffness")
        self.damping = 2.0 * self.damping_ratio * np.sqrt(self.stiffness)
        self._target: np.ndarray | None = None  # homogeneous, written in place
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        self._index: int | None = None
        self._robot: RobotModel | None = None
        self._J = np.zeros((6, 0))  # the world-aligned Jacobian its call writes

    @property
    def target(self) -> pin.SE3 | None:
        """Desired pad pose (a copy; ``None`` before :meth:`set_target` or :meth:`reset`)."""
        return None if self._target is None else pin.SE3(self._target)

    # ------------------------------------------------------------ reference

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the desired pad pose, its twist and twist derivative.

        Args:
            T_world_target: Desired pose of the pad site.
            velocity: ``(ṗ_d, ω_d)`` ``(6,)`` [m/s, rad/s], world frame (default 0).
            acceleration: ``(p̈_d, ω̇_d)`` ``(6,)`` [m/s², rad/s²], world frame (default 0).
        """
        pose, twist, rate = check_pose_reference(T_world_target, velocity, acceleration)
        if self._target is None:
            self._target = pose
        else:
            self._target[:] = pose
        self.target_velocity[:] = twist
        self.target_acceleration[:] = rate

    def reset(self, ctx: Context) -> None:
        """Check the pad exists; latch the current pad pose as target if none is set."""
        k = self._pad_index(ctx)
        if self._target is None:
            self.set_target(ctx.state.T_world_pad[k])

    def _pad_index(self, ctx: Context) -> int:
        robot = ctx.state.robot
        if self._index is None or self._robot is not robot:
            names = [p.name for p in robot.pads]
            if self.pad not in names:
                raise ConfigurationError(
                    f"PadPose: unknown pad {self.pad!r}; the model's pads are {names}"
                )
            self._index, self._robot = names.index(self.pad), robot
        return self._index

    # ------------------------------------------------------------ errors

    def pose(self, ctx: Context) -> pin.SE3:
        """Current pose of the pad site."""
        return ctx.state.T_world_pad[self._pad_index(ctx)]

    def velocity(self, ctx: Context) -> np.ndarray:
        """World-aligned twist ``(ṗ, ω)`` ``(6,)`` of the pad site [m/s, rad/s]."""
        return ctx.state.pad_kinematics(self._pad_index(ctx)).velocity

    def error(self, ctx: Context) -> np.ndarray:
        """``e = (p − p_d, log(R R_dᵀ))`` ``(6,)`` [m, rad], world frame."""
        if self._target is None:
            self.reset(ctx)
        target = self.target
        assert target is not None
        return pose_error(self.pose(ctx), target)

    def error_rate(self, ctx: Context) -> np.ndarray:
        """``ė = (ṗ − ṗ_d, ω − ω_d)`` ``(6,)`` [m/s, rad/s]."""
        return self.velocity(ctx) - self.target_velocity

    # ------------------------------------------------------------ task

    def jacobian(self, ctx: Context) -> np.ndarray:
        """World-aligned Jacobian ``(6, nv)`` of the pad site."""
        return ctx.state.pad_kinematics(self._pad_index(ctx)).J

    def drift(self, ctx: Context) -> np.ndarray:
        """``J̇v = (R (a_v + ω × v), R a_ω)`` ``(6,)`` [m/s², rad/s²]."""
        return ctx.state.pad_kinematics(self._pad_index(ctx)).drift

    def desired_acceleration(self, ctx: Context) -> np.ndarray:
        """``a_d − K e − D ė`` ``(6,)`` [m/s², rad/s²]."""
        return (
            self.target_acceleration
            - self.stiffness * self.error(ctx)
            - self.damping * self.error_rate(ctx)
        )

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """The cost ``½ ‖J q̈ + J̇v − a_des‖²_W`` in one kernel call
        (:func:`wbc.tasks.frame_pose.pad_pose`, which writes the world-aligned Jacobian
        into the task's own array on the way)."""
        if self._target is None:
            self.reset(ctx)
        assert self._target is not None
        k = self._pad_index(ctx)
        nv = ctx.layout.nv
        if self._J.shape != (6, nv):
            self._J = np.zeros((6, nv))
        T_pads, J_pads, v_pads, a_pads = ctx.state.pad_arrays
        pad_pose(
            T_pads,
            J_pads,
            v_pads,
            a_pads,
            k,
            self._target,
            self.target_velocity,
            self.target_acceleration,
            self.stiffness,
            self.damping,
            self._row_weights(6),
            self._J,
            H,
            g,
        )


# ---------------------------------------------------------------- kernels


@kernel
def pad_pose(
    T_pads: np.ndarray,
    J_pads: np.ndarray,
    v_pads: np.ndarray,
    a_pads: np.ndarray,
    k: int,
    target: np.ndarray,
    target_velocity: np.ndarray,
    target_acceleration: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    w: np.ndarray,
    J: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
) -> None:
    r"""``½ ‖J q̈ + J̇v − a_des‖²_W`` of :class:`wbc.tasks.PadPose` added to ``H``, ``g``.

    Pad ``k``'s world-aligned Jacobian ``J = diag(R, R) J_local`` is written
    into ``J`` ``(6, nv)``, its drift is ``(R (a_v + ω × v), R a_ω)``
    (:class:`wbc.state.PadKinematics`), and ``a_des = a_d − K e − D ė`` with
    ``e`` :func:`pose_error` to ``target`` and ``ė = (R v, R ω) − ν_d``;
    ``stiffness``, ``damping`` and the row weights ``w`` are ``(6,)``.
    """
    T, Jl, v, a = T_pads[k], J_pads[k], v_pads[k], a_pads[k]
    nv = Jl.shape[1]
    for r in range(3):
        for c in range(nv):
            J[r, c] = T[r, 0] * Jl[0, c] + T[r, 1] * Jl[1, c] + T[r, 2] * Jl[2, c]
            J[3 + r, c] = T[r, 0] * Jl[3, c] + T[r, 1] * Jl[4, c] + T[r, 2] * Jl[5, c]
    # ω × v (LOCAL), for the classical acceleration of the site
    cx = v[4] * v[2] - v[5] * v[1]
    cy = v[5] * v[0] - v[3] * v[2]
    cz = v[3] * v[1] - v[4] * v[0]
    local = np.empty(12)  # LOCAL twist and drift, then rotated
    local[0], local[1], local[2] = v[0], v[1], v[2]
    local[3], local[4], local[5] = v[3], v[4], v[5]
    local[6], local[7], local[8] = a[0] + cx, a[1] + cy, a[2] + cz
    local[9], local[10], local[11] = a[3], a[4], a[5]
    world = np.empty(12)
    for block in range(4):
        o = 3 * block
        for r in range(3):
            world[o + r] = T[r, 0] * local[o] + T[r, 1] * local[o + 1] + T[r, 2] * local[o + 2]
    e = np.empty(6)
    pose_error_kernel(T, target, e)
    residual = np.empty(6)  # a_des − J̇v
    for i in range(6):
        rate = world[i] - target_velocity[i]
        spring = stiffness[i] * e[i] + damping[i] * rate
        residual[i] = target_acceleration[i] - spring - world[6 + i]
    add_least_squares(H, g, J, residual, w)


def _warm_up() -> None:
    nv, z, e = 7, np.zeros(6), np.ones(6)
    J, H = np.zeros((6, nv)), np.zeros((nv, nv))
    pad_pose(
        np.tile(np.eye(4), (1, 1, 1)), np.zeros((1, 6, nv)), np.zeros((1, 6)), np.zeros((1, 6)),
        0, np.eye(4), z, z, e, e, e, J, H, np.zeros(nv),
    )  # fmt: skip
