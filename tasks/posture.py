r"""Joint posture of the actuated joints, in the null space of higher tasks.

.. math::

    \ddot q_{des} = K_n (q_0 - q) - D_n \dot q, \qquad D_n = 2 \zeta \sqrt{K_n}

The cost ``‖N (q̈ − q̈_des)‖²`` uses the projector ``N = I − J⁺ J`` onto the
null space of the stacked grasp-contact Jacobians and of the Jacobians of the
tasks given in ``null_space_of``, so the posture only uses the redundancy
(the arms' self-motion) and cannot pull on the object or the contacts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.exceptions import ConfigurationError
from wbc.gains import check_damping_ratio
from wbc.jit import kernel, warms
from wbc.layout import Context
from wbc.linalg import null_space_projector, null_space_projector_into
from wbc.task import AccelerationTask, Objective, Task, add_objective, cached_vector


class Posture(Task):
    """Joint posture task.

    Args:
        stiffness: ``K_n`` [1/s²] (acceleration gain), scalar or per actuated joint.

    Keyword Args:
        damping_ratio: ``ζ`` [-].
        target: Posture ``q₀`` of the actuated joints ``(na,)`` [rad]; default:
            the configuration at :meth:`reset`.
        null_space_of: Acceleration tasks whose Jacobians the posture must not
            disturb (the grasp contacts are always included).
        weight: Task weight.
    """

    name = "posture"

    def __init__(
        self,
        stiffness: float | np.ndarray = 25.0,
        *,
        damping_ratio: float = 1.0,
        target: np.ndarray | None = None,
        null_space_of: Sequence[AccelerationTask] = (),
        weight: float = 1e-2,
    ) -> None:
        super().__init__(weight=weight)
        k = np.asarray(stiffness, dtype=float)
        if not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ConfigurationError(f"posture stiffness must be >= 0, got {stiffness!r}")
        self.damping_ratio = check_damping_ratio(damping_ratio)
        self.stiffness = k
        self.target = None if target is None else np.asarray(target, dtype=float).copy()
        self.null_space_of = list(null_space_of)

    def reset(self, ctx: Context) -> None:
        na = ctx.state.robot.na
        if self.target is None:
            self.target = ctx.state.q_actuated.copy()
        if self.target.shape != (na,):
            raise ConfigurationError(
                f"posture target has shape {self.target.shape}, expected ({na},)"
            )
        if self.stiffness.ndim and self.stiffness.shape != (na,):
            raise ConfigurationError(
                f"posture stiffness has shape {self.stiffness.shape}, expected () or ({na},)"
            )

    def error(self, ctx: Context) -> np.ndarray:
        """``q − q₀`` of the actuated joints ``(na,)`` [rad]."""
        if self.target is None:
            self.reset(ctx)
        assert self.target is not None
        return ctx.state.q_actuated - self.target

    def potential_energy(self, ctx: Context) -> float:
        """``½ Δqᵀ K_n Δq``, ``K_n`` read as a stiffness per unit inertia [J/(kg·m²)]."""
        e = self.error(ctx)
        return 0.5 * float(np.sum(self.stiffness * e * e))

    def _constrained_jacobian(self, ctx: Context) -> np.ndarray:
        """The contact Jacobians stacked over those of :attr:`null_space_of`."""
        state = ctx.state
        tasks = self.null_space_of
        if len(tasks) == 1 and tasks[0].jacobian(ctx) is state.J_object:
            return state.J_contacts_object  # the object impedance: already stacked
        jacobians = [t.jacobian(ctx) for t in tasks]
        if not jacobians:
            return state.J_contacts
        return np.vstack([state.J_contacts, *jacobians])

    def projector(self, ctx: Context) -> np.ndarray:
        """``N = I − J⁺J``, shape ``(nv, nv)``."""
        J = self._constrained_jacobian(ctx)
        nv = ctx.state.model.nv
        if J.shape[0] == 0:
            return np.eye(nv)
        try:  # J has full row rank away from singularities: N = I − Jᵀ(JJᵀ)⁻¹J
            return null_space_projector(J)
        except np.linalg.LinAlgError:
            return np.eye(nv) - np.linalg.pinv(J, rcond=1e-8) @ J

    def _terms(self, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
        """Projector ``N`` and desired acceleration ``q̈_des`` ``(nv,)``."""
        state = ctx.state
        act = state.robot.actuated_v
        qdd_des = np.zeros(state.model.nv)
        damping = 2.0 * self.damping_ratio * np.sqrt(self.stiffness)
        qdd_des[act] = -self.stiffness * self.error(ctx) - damping * state.v[act]
        return self.projector(ctx), qdd_des

    def compute(self, ctx: Context) -> Objective:
        N, qdd_des = self._terms(ctx)
        A = np.zeros((N.shape[0], ctx.layout.n))
        A[:, ctx.layout.qdd] = N
        return Objective(A, N @ qdd_des, self.weight)

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """The cost in one kernel call (:func:`wbc.tasks.posture.posture`).

        ``N`` is symmetric and idempotent (``NᵀN = N``): ``H_qq += w N``,
        ``g_q −= w N q̈_des``. With a weight per joint, or if the Jacobians
        have lost rank (the kernel adds nothing), the cost of :meth:`compute`
        (the pseudo-inverse projector) is added instead.
        """
        if self.target is None:
            self.reset(ctx)
        assert self.target is not None
        weight = self.weight
        if isinstance(weight, (float, int)):  # a scalar (check_weight makes it a float)
            robot = ctx.state.robot
            added = posture(
                self._constrained_jacobian(ctx),
                ctx.state.q,
                ctx.state.v,
                robot.actuated_q,
                robot.actuated_v,
                self.target,
                cached_vector(self, "_per_joint", self.stiffness, robot.na),
                self.damping_ratio,
                float(weight),
                H,
                g,
            )
            if added:
                return
        A, b, w = self.compute(ctx)
        add_objective(H, g, A, b, w, self.name)


# ---------------------------------------------------------------- kernels


@kernel
def posture(
    J: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    q_index: np.ndarray,
    v_index: np.ndarray,
    target: np.ndarray,
    stiffness: np.ndarray,
    zeta: float,
    weight: float,
    H: np.ndarray,
    g: np.ndarray,
) -> bool:
    r"""``½ w ‖N (q̈ − q̈_des)‖²`` of :class:`wbc.tasks.Posture` added to ``H``, ``g``.

    ``N = I − Jᵀ(JJᵀ)⁻¹J`` (:func:`null_space_projector`) is symmetric and
    idempotent, so the cost adds ``w N`` to ``H`` and ``−w N q̈_des`` to ``g``;
    ``q̈_des`` is ``−K (q − q₀) − 2ζ√K q̇`` on the actuated velocities
    ``v_index`` (positions ``q_index``), zero elsewhere.

    Returns:
        False (with ``H``, ``g`` untouched) if ``J`` has lost row rank, else True.
    """
    nv = v.shape[0]
    if J.shape[0] == 0:
        N = np.eye(nv)
    else:
        N = np.zeros((nv, nv))
        if not null_space_projector_into(J, N):
            return False
    qdd = np.zeros(nv)
    for k in range(v_index.shape[0]):
        kk = stiffness[k]
        i = v_index[k]
        qdd[i] = -kk * (q[q_index[k]] - target[k]) - 2.0 * zeta * np.sqrt(kk) * v[i]
    for a in range(nv):
        s = 0.0
        for b in range(nv):
            H[a, b] += weight * N[a, b]
            s += N[a, b] * qdd[b]
        g[a] -= weight * s
    return True


@warms
def _warm_up() -> None:
    z1, e = np.zeros(6), np.eye(6)
    frozen = np.zeros(6)
    frozen.flags.writeable = False
    index = np.arange(3, dtype=np.int64)
    H, g = np.zeros((12, 12)), np.zeros(12)
    posture(e[:3].copy(), frozen, frozen, index, index, z1[:3], z1[:3], 1.0, 1.0, H, g)
