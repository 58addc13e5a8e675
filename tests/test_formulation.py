r"""Tests of wbc.formulation: the QP solution against the constrained dynamics.

From the torques ``τ`` the QP returns, the grasped dynamics

.. math::

    M \ddot q + h = S^T \tau + J_c^T \lambda, \qquad
    J_c \ddot q = r = -\dot J_c v - K_d J_c v - K_p e

(``r``: the Baumgarte right-hand side of :meth:`Formulation.equalities`)
determine ``q̈`` and ``λ`` uniquely (``J_c`` has full row rank). They are
recomputed here three ways and compared with the QP's own ``q̈``, ``λ``:

* the KKT system ``[M, −J_cᵀ; J_c, 0] [q̈; λ] = [Sᵀτ − h; r]``;
* the operational-space closed form: ``J_c M⁻¹(Sᵀτ − h + J_cᵀλ) = r`` gives
  ``λ = (J_c M⁻¹ J_cᵀ)⁻¹ (r − J_c M⁻¹ (Sᵀτ − h))``;
* the projected dynamics (Aghili 2005; Mistry & Righetti 2012): with
  ``P = I − J_c⁺ J_c`` (``P J_cᵀ = 0``), ``P M q̈ = P (Sᵀτ − h)`` and
  ``(I − P) q̈ = J_c⁺ r``, so ``(P M + I − P) q̈ = P (Sᵀτ − h) + J_c⁺ r``; then
  ``λ = (J_c J_cᵀ)⁻¹ J_c (M q̈ + h − Sᵀτ)``.

Each case is solved at the initial grasp (``v = 0``) and after 5 closed-loop
cycles in MuJoCo (``v ≠ 0``), with the object target 1 cm above and 0.05 rad
about ``z`` from the initial pose, so that the impedance asks for a non-zero
acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

from wbc.constraints import EnergyTank
from wbc.controller import QPController
from wbc.damping import damping_from_ratio
from wbc.formulation import Assembly, Formulation
from wbc.state import State
from wbc.tasks import Regularization, pose_error
from wbc.wrench_cone import contact_wrench_cone, inner_friction_coefficient

STACKS = [(0, "scenario"), (5, "scenario"), (0, "exact"), (5, "exact")]


@dataclass
class Solved:
    controller: QPController
    state: State
    tau: np.ndarray
    x: np.ndarray
    scenario: object

    @property
    def assembly(self) -> Assembly:
        assert self.controller.last_assembly is not None
        return self.controller.last_assembly

    @property
    def actuated(self) -> np.ndarray:
        """Pinocchio ``v`` index of each actuator's joint, by name (not ``robot.actuated_v``)."""
        robot = self.state.robot
        m = robot.mj_model
        names = [m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)]
        return np.array([robot.model.joints[robot.model.getJointId(n)].idx_v for n in names])

    @property
    def generalized_torque(self) -> np.ndarray:
        """``Sᵀ τ`` ``(nv,)``."""
        f = np.zeros(self.state.robot.nv)
        f[self.actuated] = self.tau
        return f

    @property
    def rhs(self) -> np.ndarray:
        F = self.controller.formulation
        damped = F.damped_velocity(F.context(self.state, self.controller.dt)).reshape(-1, 6)
        return np.concatenate(
            [
                -c.drift - F.contact_damping * v - F.contact_stiffness * c.error
                for c, v in zip(self.state.contacts, damped, strict=True)
            ]
        )


@pytest.fixture(scope="module", params=STACKS, ids=[f"{s}-{n}steps" for n, s in STACKS])
def solved(request: pytest.FixtureRequest, new_grasp_scene) -> Solved:
    """One QP solve after ``steps`` closed-loop cycles.

    ``"scenario"`` is the scenario's stack; ``"exact"`` the same without
    Regularization, whose 1e-6 weights on ``q̈, λ, τ`` trade ~2e-4 m/s² of object
    acceleration for smaller torques: only there is the impedance task met exactly.
    """
    steps, stack = request.param
    scene = new_grasp_scene()
    sc = scene.scenario
    T0 = sc.initial_object
    sc.impedance.set_target(
        pin.SE3(T0.rotation @ pin.exp3(np.array([0.0, 0.0, 0.05])), T0.translation + [0, 0, 0.01])
    )
    controller = scene.controller
    if stack == "exact":
        tasks = [t for t in controller.tasks if not isinstance(t, Regularization)]
        controller = QPController(
            scene.robot, tasks, controller.constraints, solver="proxsuite", dt=controller.dt
        )
        controller.reset(scene.state)
    scene.run(steps, controller)
    tau = controller.step(scene.state)
    assert not controller.info.fallback, controller.info.reason
    assert controller.last_result is not None and controller.last_result.success
    if steps:
        assert np.abs(scene.state.v).max() > 1e-3
    return Solved(controller, scene.state, tau, controller.last_result.x.copy(), sc)


def test_rows_of_the_assembly(solved: Solved) -> None:
    rows = {b.name: (b.kind, b.rows.stop - b.rows.start) for b in solved.assembly.blocks}
    assert rows == {
        "dynamics": ("eq", 6),
        "grasp_left": ("eq", 6),
        "grasp_right": ("eq", 6),
        "contact_wrench_cone": ("in", 32),
        "normal_force": ("in", 2),
        "torque_limits": ("in", 14),
        "joint_limits": ("in", 14),  # two-sided q̈ bounds, one row per joint
        "energy_tank": ("in", 1),
    }
    layout = solved.assembly.ctx.layout
    assert layout.n == 20 + 12 and layout.contact_names == ("left", "right")


def test_torque_is_the_affine_map_of_x(solved: Solved) -> None:
    ctx, x, state = solved.assembly.ctx, solved.x, solved.state
    # the controller's torque is exactly the map's; the map is T x + t₀ up to
    # the round-off of its summation order (one compiled loop, not BLAS)
    np.testing.assert_array_equal(solved.tau, ctx.torques(x))
    np.testing.assert_allclose(solved.tau, ctx.tau_matrix @ x + ctx.tau_offset, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(solved.controller.info.tau, solved.tau)
    # the actuated rows of the dynamics, written out
    qdd, lam = x[:20], x[20:]
    f = state.M @ qdd + state.h - state.J_contacts.T @ lam
    np.testing.assert_allclose(solved.tau, f[solved.actuated], rtol=0, atol=1e-10)
    np.testing.assert_allclose(solved.controller.info.qdd, qdd, atol=0)
    np.testing.assert_allclose(solved.controller.info.wrenches, lam.reshape(2, 6), atol=0)


def test_torque_map_names_a_decision_vector_of_the_wrong_size(solved: Solved) -> None:
    from wbc.exceptions import ConfigurationError

    ctx = solved.assembly.ctx
    with pytest.raises(ConfigurationError, match=r"x has shape \(31,\), expected \(32,\)"):
        ctx.torques(np.zeros(31))
    # any array-like of the right size is taken, as float64
    np.testing.assert_array_equal(ctx.torques(list(solved.x)), solved.tau)


def test_full_dynamics_hold(solved: Solved) -> None:
    state, info = solved.state, solved.controller.info
    residual = (
        state.M @ info.qdd
        + state.h
        - solved.generalized_torque
        - state.J_contacts.T @ info.wrenches.reshape(-1)
    )
    np.testing.assert_allclose(residual, 0.0, atol=1e-8)
    # and the no-slip rows
    np.testing.assert_allclose(state.J_contacts @ info.qdd, solved.rhs, atol=1e-8)


def test_kkt_dynamics_reproduce_the_qp(solved: Solved) -> None:
    state, info = solved.state, solved.controller.info
    M, Jc, h = state.M, state.J_contacts, state.h
    nv, k = M.shape[0], Jc.shape[0]
    kkt = np.block([[M, -Jc.T], [Jc, np.zeros((k, k))]])
    sol = np.linalg.solve(kkt, np.concatenate([solved.generalized_torque - h, solved.rhs]))
    np.testing.assert_allclose(sol[:nv], info.qdd, rtol=0, atol=1e-6)
    np.testing.assert_allclose(sol[nv:], info.wrenches.reshape(-1), rtol=0, atol=1e-6)
    assert info.wrenches[:, 2].min() > 20.0  # the hands squeeze (30 N setpoint)


def test_operational_space_dynamics_reproduce_the_qp(solved: Solved) -> None:
    state, info = solved.state, solved.controller.info
    M_inv = np.linalg.inv(state.M)
    Jc, f = state.J_contacts, solved.generalized_torque - state.h
    lam = np.linalg.solve(Jc @ M_inv @ Jc.T, solved.rhs - Jc @ M_inv @ f)
    qdd = M_inv @ (f + Jc.T @ lam)
    np.testing.assert_allclose(lam, info.wrenches.reshape(-1), rtol=0, atol=1e-6)
    np.testing.assert_allclose(qdd, info.qdd, rtol=0, atol=1e-6)


def test_projected_dynamics_reproduce_the_qp(solved: Solved) -> None:
    state, info = solved.state, solved.controller.info
    M, Jc, h = state.M, state.J_contacts, state.h
    nv = M.shape[0]
    Jc_pinv = np.linalg.pinv(Jc)
    P = np.eye(nv) - Jc_pinv @ Jc
    np.testing.assert_allclose(P @ Jc.T, 0.0, atol=1e-10)
    M_c = P @ M + np.eye(nv) - P
    qdd = np.linalg.solve(M_c, P @ (solved.generalized_torque - h) + Jc_pinv @ solved.rhs)
    lam = np.linalg.solve(Jc @ Jc.T, Jc @ (M @ qdd + h - solved.generalized_torque))
    np.testing.assert_allclose(qdd, info.qdd, rtol=0, atol=1e-6)
    np.testing.assert_allclose(lam, info.wrenches.reshape(-1), rtol=0, atol=1e-6)


def test_every_inequality_holds(solved: Solved) -> None:
    qp, x = solved.assembly.qp, solved.x
    Cx = qp.C @ x
    assert np.all(Cx <= qp.u + 1e-7) and np.all(Cx >= qp.l - 1e-7)
    state, info = solved.state, solved.controller.info
    params = solved.scenario.params
    # cones, rebuilt from the pad sizes and the inner friction coefficient
    mu = inner_friction_coefficient(params["object_friction"], safety=params["friction_safety"])
    for k, pad in enumerate(c.pad for c in state.grasp):
        U = contact_wrench_cone(mu, 0.9 * pad.half_length, 0.9 * pad.half_width)
        assert np.max(U @ info.wrenches[k]) <= 1e-7
    assert info.wrenches[:, 2].min() >= 1.0 - 1e-7  # NormalForceLimits(1.0)
    assert np.all(np.abs(solved.tau) <= 0.99 * state.robot.torque_limit + 1e-7)
    # the tank row: v_aᵀ τ ≤ vᵀ g − V̇ + (T − T_min − δ)/Δt
    tank = next(c for c in solved.controller.constraints if isinstance(c, EnergyTank))
    imp = solved.scenario.impedance
    e = pose_error(state.T_world_object, imp.target)
    e_rate = state.v_object - imp.reference_rate * imp.target_velocity
    budget = max(tank.energy - tank.minimum - tank.margin, 0.0) / solved.controller.dt
    power = float(state.v[solved.actuated] @ solved.tau)  # v_aᵀ τ
    assert power <= float(state.v @ state.g) - float(e @ imp.K @ e_rate) + budget + 1e-7


@pytest.mark.parametrize(
    "solved", [(0, "exact"), (5, "exact")], indirect=True, ids=["exact-0steps", "exact-5steps"]
)
def test_object_acceleration_is_the_impedance_command(solved: Solved) -> None:
    """The task is exactly satisfiable, so ``J_o q̈ + J̇_o v = ν̇_des``."""
    state, imp = solved.state, solved.scenario.impedance
    assert imp.reference_rate == 1.0  # the tank granted the whole target step
    assert imp.target.isApprox(imp.requested_target, 1e-12)
    Lambda = state.object_inertia
    e = pose_error(state.T_world_object, imp.target)
    e_rate = state.v_object - imp.target_velocity
    D = damping_from_ratio(imp.K, Lambda, imp.damping_ratio)
    a_des = imp.target_acceleration - np.linalg.solve(Lambda, imp.K @ e + D @ e_rate)
    a = state.J_object @ solved.controller.info.qdd + state.a_object_drift
    assert np.abs(a_des).max() > 1.0  # 1 cm and 0.05 rad away from the target
    np.testing.assert_allclose(a, a_des, rtol=0, atol=1e-6)


# ---------------------------------------------------------------- in-place assembly


class _Rows:
    """A constraint returning fixed rows (possibly of a wrong shape)."""

    def __init__(self, rows, name: str = "rows") -> None:
        self.rows, self.name = rows, name

    def compute(self, ctx):
        return self.rows


def _formulation_and_context(grasp_state: State):
    from wbc.formulation import Formulation

    formulation = Formulation()
    return formulation, formulation.context(grasp_state, 1e-3)


def test_assembly_reuses_its_buffers_and_follows_row_changes(grasp_state: State) -> None:
    from wbc.constraint import Equality, Inequality

    formulation, ctx = _formulation_and_context(grasp_state)
    n = ctx.layout.n
    one = _Rows(Inequality(np.ones((1, n)), np.zeros(1), np.ones(1)), "one")
    first = formulation.assemble(ctx, [Regularization()], [one])
    kept = first.qp.copy()
    again = formulation.assemble(ctx, [Regularization()], [one])
    assert again.qp.H is first.qp.H and again.qp.C is first.qp.C  # no allocation per tick
    for block in ("H", "g", "A", "b", "C", "l", "u"):
        np.testing.assert_array_equal(getattr(again.qp, block), getattr(kept, block))
    # a constraint whose row count changes gets fresh buffers and row blocks
    three = _Rows(Inequality(np.ones((3, n)), np.zeros(3), np.ones(3)), "three")
    eq = _Rows(Equality(np.ones((2, n)), np.ones(2)), "eq")
    changed = formulation.assemble(ctx, [Regularization()], [three, eq])
    assert changed.qp.C.shape == (3, n) and changed.qp.A.shape == (kept.A.shape[0] + 2, n)
    blocks = {b.name: (b.kind, b.rows) for b in changed.blocks}
    assert blocks["three"] == ("in", slice(0, 3))
    assert blocks["eq"] == ("eq", slice(kept.A.shape[0], kept.A.shape[0] + 2))
    np.testing.assert_array_equal(changed.qp.b[-2:], 1.0)


@pytest.mark.parametrize("kind", ["equality", "inequality"])
def test_a_constraint_of_the_wrong_width_is_named(grasp_state: State, kind: str) -> None:
    from wbc.constraint import Equality, Inequality
    from wbc.exceptions import ConfigurationError

    formulation, ctx = _formulation_and_context(grasp_state)
    n = ctx.layout.n
    rows = (
        Equality(np.ones((2, n - 1)), np.ones(2))
        if kind == "equality"
        else Inequality(np.ones((2, n - 1)), np.zeros(2), np.ones(2))
    )
    with pytest.raises(ConfigurationError, match=f"'bad'.*\\(2, {n - 1}\\).*n = {n}"):
        formulation.assemble(ctx, [], [_Rows(rows, "bad")])


def test_a_constraint_that_returns_no_rows_object_is_named(grasp_state: State) -> None:
    from wbc.exceptions import ConfigurationError

    formulation, ctx = _formulation_and_context(grasp_state)
    with pytest.raises(ConfigurationError, match="'bad' returned tuple, expected"):
        formulation.assemble(ctx, [], [_Rows((np.ones((1, ctx.layout.n)), np.ones(1)), "bad")])


def test_bounds_of_the_wrong_length_are_named(grasp_state: State) -> None:
    from wbc.constraint import Inequality
    from wbc.exceptions import ConfigurationError

    formulation, ctx = _formulation_and_context(grasp_state)
    n = ctx.layout.n
    good = _Rows(Inequality(np.ones((2, n)), np.zeros(2), np.ones(2)), "good")
    formulation.assemble(ctx, [], [good])
    # the same row count, one bound short: caught although C kept its shape
    bad = _Rows(Inequality(np.ones((2, n)), np.zeros(2), np.ones(1)), "good")
    with pytest.raises(ConfigurationError, match=r"'good'.*u \(1,\) for n"):
        formulation.assemble(ctx, [], [bad])


def test_rows_that_change_kind_move_to_the_other_block(grasp_state: State) -> None:
    from wbc.constraint import Equality, Inequality

    formulation, ctx = _formulation_and_context(grasp_state)
    n = ctx.layout.n
    first = formulation.assemble(
        ctx, [], [_Rows(Inequality(np.ones((2, n)), np.zeros(2), np.ones(2)), "flip")]
    )
    m_eq = first.qp.A.shape[0]
    assert first.qp.C.shape == (2, n)
    second = formulation.assemble(
        ctx, [], [_Rows(Equality(2 * np.ones((2, n)), np.ones(2)), "flip")]
    )
    assert second.qp.C.shape == (0, n) and second.qp.A.shape == (m_eq + 2, n)
    np.testing.assert_array_equal(second.qp.A[m_eq:], 2.0)
    assert {b.name: b.kind for b in second.blocks}["flip"] == "eq"


class _Copied:
    """A plain constraint delegating to another's ``compute``: the copy path."""

    def __init__(self, constraint) -> None:
        self.constraint, self.name = constraint, constraint.name

    def compute(self, ctx):
        return self.constraint.compute(ctx)


def _built_in_constraints():
    from wbc.constraints import ContactWrenchCone, NormalForceLimits, TorqueLimits
    from wbc.tasks import ObjectImpedance

    spring = ObjectImpedance(800.0, 20.0)
    return spring, {
        "cone": ContactWrenchCone(0.8),
        "normal": NormalForceLimits(2.0, maximum=60.0),
        "torque": TorqueLimits(scale=0.95),
        "tank": EnergyTank([spring], initial=0.5),
    }


def test_rows_written_in_place_equal_the_copied_ones(grasp_state: State) -> None:
    """The built-ins write their rows into the QP's buffers; the same stacks
    through ``compute`` and a copy give the same QP, bit for bit, also when
    the stack changes and the rows move (the views are new and zero)."""
    from wbc.formulation import Formulation

    ctx = Formulation().context(grasp_state, 1e-3)
    spring_a, a = _built_in_constraints()
    spring_b, b = _built_in_constraints()
    in_place, copied = Formulation(), Formulation()
    for names in (
        ["cone", "normal", "torque", "tank"],
        ["cone", "normal", "torque", "tank"],  # the same layout: unchanged rows are kept
        ["torque", "cone"],
        ["normal", "tank", "cone", "torque"],
    ):
        one = in_place.assemble(ctx, [spring_a], [a[k] for k in names])
        two = copied.assemble(ctx, [spring_b], [_Copied(b[k]) for k in names])
        assert [(k.name, k.kind, k.rows) for k in one.blocks] == [
            (k.name, k.kind, k.rows) for k in two.blocks
        ]
        for block in ("H", "g", "A", "b", "C", "l", "u"):
            np.testing.assert_array_equal(getattr(one.qp, block), getattr(two.qp, block))
        assert a["tank"].energy == b["tank"].energy


def test_compute_returns_the_rows_compute_into_writes(grasp_state: State) -> None:
    from wbc.formulation import Formulation

    ctx = Formulation().context(grasp_state, 1e-3)
    _, a = _built_in_constraints()
    _, b = _built_in_constraints()
    n = ctx.layout.n
    for key in a:
        rows = a[key].compute(ctx)
        m = b[key].row_count(ctx)
        C, l, u = np.zeros((m, n)), np.zeros(m), np.zeros(m)
        b[key].compute_into(ctx, C, l, u)
        assert rows.C.shape == (m, n) and m > 0, key
        for got, want in zip((C, l, u), rows, strict=True):
            np.testing.assert_array_equal(got, want)


def test_a_wrong_row_count_is_named(grasp_state: State) -> None:
    from wbc.constraints import TorqueLimits
    from wbc.exceptions import ConfigurationError

    class Miscounted(TorqueLimits):
        name = "miscounted"

        def row_count(self, ctx):
            return -1

    formulation, ctx = _formulation_and_context(grasp_state)
    with pytest.raises(ConfigurationError, match="'miscounted' counted -1 rows"):
        formulation.assemble(ctx, [], [Miscounted()])


def test_a_subclass_that_overrides_compute_into_is_assembled_through_it(
    grasp_state: State,
) -> None:
    """``compute_into`` is the one method of an in-place constraint: a subclass's
    override is what the QP gets, and ``compute`` follows it."""
    from wbc.constraints import TorqueLimits

    class Halved(TorqueLimits):
        name = "halved"

        def compute_into(self, ctx, C, l, u):
            super().compute_into(ctx, C, l, u)
            l *= 0.5
            u *= 0.5

    formulation, ctx = _formulation_and_context(grasp_state)
    halved = formulation.assemble(ctx, [], [Halved()]).qp.copy()
    plain = Formulation().assemble(ctx, [], [TorqueLimits()]).qp
    np.testing.assert_array_equal(halved.C, plain.C)
    np.testing.assert_array_equal(halved.u, 0.5 * plain.u)
    np.testing.assert_array_equal(Halved().compute(ctx).u, halved.u)


def test_a_stack_mixing_in_place_and_copied_constraints_gives_the_same_qp(
    grasp_state: State,
) -> None:
    """A constraint written in NumPy (``compute``) among the built-ins costs only its
    own copy: the others still write in place, and the QP is the same."""
    spring_a, a = _built_in_constraints()
    spring_b, b = _built_in_constraints()
    formulation, ctx = _formulation_and_context(grasp_state)
    mixed = formulation.assemble(
        ctx, [spring_a], [a["cone"], _Copied(a["normal"]), a["torque"], a["tank"]]
    ).qp.copy()
    plain = (
        Formulation()
        .assemble(ctx, [spring_b], [b[k] for k in ("cone", "normal", "torque", "tank")])
        .qp
    )
    for block in ("H", "g", "A", "b", "C", "l", "u"):
        np.testing.assert_array_equal(getattr(mixed, block), getattr(plain, block))
