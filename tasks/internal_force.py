r"""Internal (squeeze) force regulation through the grasp map's null space.

With ``G`` the grasp map (``w_object = G λ``) and ``[ŝ, E_r]`` an orthonormal
basis of ``null(G)`` (:func:`wbc.grasp.internal_wrench_basis`), the task asks
for

.. math::

    \hat s^T \lambda = s_d\, \hat s^T n, \qquad E_r^T \lambda = 0,

where ``n`` has a unit normal force at every contact: the squeeze
``s = (1/k) Σ f_{z,i}`` is regulated to ``s_d`` and the other internal
wrenches (for two hands: 2 shears, 3 opposing moments) to zero. Minimising
``‖λ‖`` alone would be wrong: ``G⁺`` gives zero normal force and the object
drops.

With pad force–torque sensing, an
:class:`~wbc.force_control.InternalWrenchFeedback` (keyword ``feedback``)
closes the loop on the measured wrenches: the targets ``r_d = (s_d ŝᵀn, 0)``
of these rows become the corrected ``r_ref`` of its PI law, so what the pads
really apply, not what the QP plans, meets the squeeze and the zeros.

With a :class:`~wbc.grip_reflex.GripReflex` (keyword ``reflex``) the
squeeze row's target is the reflex's ``s_ref ≥ s_d``: raised at once to the
squeeze the pads' measured load needs, decaying back to ``s_d``
(:attr:`InternalForce.squeeze_target`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.gains import check_gain
from wbc.grasp import internal_wrench_basis
from wbc.jit import kernel, warms
from wbc.layout import Context
from wbc.task import Objective, Task

if TYPE_CHECKING:
    from wbc.controller import StepInfo
    from wbc.force_control import InternalWrenchFeedback
    from wbc.grip_reflex import GripReflex


class InternalForce(Task):
    """Squeeze setpoint and zero for the other internal wrenches.

    Args:
        squeeze: Desired squeeze ``s_d`` [N] (mean normal force per contact).

    Keyword Args:
        weight: Weight [1/N²] of the squeeze row.
        rest_weight: Weight of the other internal wrench rows.
        feedback: Force feedback from the pads' F/T sensors; ``None``: open loop.
        reflex: Grip reflex from the pads' F/T sensors, which raises the
            squeeze target over ``s_d`` under load; ``None``: the target is ``s_d``.
    """

    name = "internal_force"

    def __init__(
        self,
        squeeze: float,
        *,
        weight: float = 1e-2,
        rest_weight: float = 1e-3,
        feedback: InternalWrenchFeedback | None = None,
        reflex: GripReflex | None = None,
    ) -> None:
        super().__init__(weight=weight)
        self.rest_weight = float(rest_weight)
        self.feedback = feedback
        self.reflex = reflex
        # (grasp, (weight, rest_weight), rows, squeeze scale, row weights, RᵀWR,
        #  and for add_to the squeeze row and its weight as a float)
        self._rows: tuple = (None, None)
        self._squeeze = np.zeros(1)  # [N] the setpoint s_d
        self._squeeze_target = np.zeros(1)  # [N] the row's target, read by the kernel every tick
        self.set_squeeze(squeeze)

    @property
    def squeeze(self) -> float:
        """The setpoint ``s_d`` [N]."""
        return float(self._squeeze[0])

    @squeeze.setter
    def squeeze(self, value: float) -> None:
        """Refused unless finite and ``≥ 0`` (a schedule may write it every tick)."""
        value = check_gain("squeeze", value)
        self._squeeze[0] = value
        self._squeeze_target[0] = value

    @property
    def squeeze_target(self) -> float:
        """The squeeze the row asked for last [N]: ``s_d``, or the :attr:`reflex`'s
        ``s_ref ≥ s_d`` (the setpoint until the next cost is built)."""
        return float(self._squeeze_target[0])

    def _update_target(self) -> None:
        """:attr:`squeeze_target` of this tick's setpoint (the reflex's, if any)."""
        s_d = self._squeeze[0]
        self._squeeze_target[0] = s_d if self.reflex is None else self.reflex.target(s_d)

    def set_squeeze(self, squeeze: float) -> None:
        """Change the setpoint ``s_d`` [N] (must be finite and >= 0), as
        ``task.squeeze = squeeze`` does."""
        self.squeeze = squeeze

    def _grasp_rows(self, ctx: Context) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """Rows ``[ŝᵀ; E_rᵀ]``, squeeze scale ``ŝᵀn``, weights, and ``RᵀWR`` of this grasp."""
        # null(G) is fixed in contact coordinates while the grasp lasts (G only
        # rotates with the object), so the rows are computed once per grasp
        self._update_rows(ctx)
        return self._rows[2:6]

    def _update_rows(self, ctx: Context) -> None:
        """Recompute :attr:`_rows` if the grasp or the weights changed."""
        cached = self._rows
        if cached[0] is ctx.state.grasp and cached[1] == (self.weight, self.rest_weight):
            return
        basis = internal_wrench_basis(ctx.state.G)
        normal = np.zeros(6 * ctx.layout.n_contacts)
        normal[2::6] = 1.0
        rows = np.ascontiguousarray(np.vstack([basis.squeeze, basis.rest.T]))
        w = np.full(rows.shape[0], self.rest_weight)
        w[0] = self.weight
        scale = float(basis.squeeze @ normal)
        self._rows = (
            ctx.state.grasp,
            (self.weight, self.rest_weight),
            rows,
            scale,
            w,
            rows.T @ (rows * w[:, None]),
            rows[0],
            float(w[0]),
        )

    def compute(self, ctx: Context) -> Objective:
        layout = ctx.layout
        if layout.n_contacts < 2:
            return Objective.empty(layout.n)
        rows, scale, w, _ = self._grasp_rows(ctx)
        A = np.zeros((rows.shape[0], layout.n))
        A[:, layout.wrenches] = rows
        self._update_target()
        return Objective(A, self._target(rows, scale), w.copy())

    def _target(self, rows: np.ndarray, scale: float) -> np.ndarray:
        """The rows' target: ``r_d = (s ŝᵀn, 0, …)`` with ``s`` the
        :attr:`squeeze_target`, or with :attr:`feedback` its ``r_ref``."""
        b = np.zeros(rows.shape[0])
        b[0] = self._squeeze_target[0] * scale
        return b if self.feedback is None else self.feedback.reference(b, rows)

    def reset(self, ctx: Context) -> None:
        if self.feedback is not None:
            self.feedback.reset()
        if self.reflex is not None:
            self.reflex.reset()

    def after_step(self, ctx: Context, info: StepInfo) -> None:
        """Feed :attr:`reflex` the tick's measured pads, and :attr:`feedback` those
        and the wrenches last planned (none after a fallback cycle); nothing
        without either."""
        if ctx.layout.n_contacts < 2:
            return
        if self.reflex is not None:
            self.reflex.update(ctx.state)
        if self.feedback is None:
            return
        self._update_rows(ctx)
        planned = None if info.fallback or not info.success else info.wrenches
        self.feedback.update(ctx.state, self._rows[2], planned)

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """Only the wrench block, with ``RᵀWR`` fixed while the grasp lasts
        (:func:`wbc.tasks.internal_force.add_block`); nothing with fewer than two contacts."""
        layout = ctx.layout
        if layout.n_contacts < 2:
            return
        self._update_rows(ctx)
        _, _, rows, scale, w, RtWR, squeeze_row, w0 = self._rows
        if self.reflex is not None:
            self._update_target()
        if self.feedback is None:
            add_block(H, g, layout.nv, RtWR, w0, self._squeeze_target, scale, squeeze_row)
            return
        block = slice(layout.nv, layout.nv + rows.shape[1])
        H[block, block] += RtWR
        g[block] -= rows.T @ (w * self._target(rows, scale))


# ---------------------------------------------------------------- kernels


@kernel
def add_block(
    H: np.ndarray,
    g: np.ndarray,
    start: int,
    H_block: np.ndarray,
    weight: float,
    setpoint: np.ndarray,
    scale: float,
    g_block: np.ndarray,
) -> None:
    """``H[s:s+m, s:s+m] += H_block``, ``g[s:s+m] −= c · g_block`` in place
    (``s = start``, ``c = weight · setpoint[0] · scale``)."""
    scale = weight * setpoint[0] * scale
    m = H_block.shape[0]
    for a in range(m):
        g[start + a] -= scale * g_block[a]
        for b in range(m):
            H[start + a, start + b] += H_block[a, b]


@warms
def _warm_up() -> None:
    z1 = np.zeros(6)
    add_block(np.zeros((6, 6)), z1.copy(), 0, np.eye(6), 1.0, z1[:1], 1.0, z1)
