"""The assembly's plan (wbc.compiled): one compiled call for the stack's kernel calls.

A plan must give bit for bit the QP and the torques that the same calls made
one by one from Python give, serve every tick while nothing it was bound for
changes, and step aside (a new plan, or none) when something does.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from conftest import GraspScene
from numba import njit

import wbc.compiled as compiled
from wbc.controller import QPController
from wbc.kernels import spring_energy
from wbc.tasks import Regularization


def _pair(new_grasp_scene: Callable[[], GraspScene]) -> tuple[GraspScene, GraspScene]:
    """Two identical scenes; the second assembles from Python (``fuse=False``)."""
    fused, plain = new_grasp_scene(), new_grasp_scene()
    plain.controller.formulation.fuse = False
    return fused, plain


def _step_both(fused: GraspScene, plain: GraspScene, steps: int) -> None:
    """Step both scenes; their torques and QPs must agree bit for bit every cycle."""
    for _ in range(steps):
        tau_f, tau_p = fused.controller.step(fused.state), plain.controller.step(plain.state)
        np.testing.assert_array_equal(tau_f, tau_p)
        qp_f, qp_p = fused.controller.last_assembly.qp, plain.controller.last_assembly.qp
        for block in ("H", "g", "A", "b", "C", "l", "u"):
            np.testing.assert_array_equal(getattr(qp_f, block), getattr(qp_p, block))
        for scene, tau in ((fused, tau_f), (plain, tau_p)):
            scene.world.write(tau)
            scene.world.advance()
            scene.state.update(*scene.world.read(), scene.world.time)
            scene.controller.after_step(scene.state)


def _plan(scene: GraspScene) -> compiled.Plan | None:
    return scene.controller.formulation._plan[1]


def test_a_plan_serves_the_grasp_stack_and_changes_no_bit(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    fused, plain = _pair(new_grasp_scene)
    _step_both(fused, plain, 3)
    plan = _plan(fused)
    assert plan is not None and _plan(plain) is None
    runs = plan.runs
    _step_both(fused, plain, 20)
    assert _plan(fused) is plan and plan.runs == runs + 20  # no setting changed
    # a new reference and squeeze every tick are not new settings: the plan reads them
    for k in range(10):
        for scene in (fused, plain):
            T = scene.state.T_world_object.copy()
            T.translation[2] += 1e-4 * k
            scene.scenario.impedance.set_target(T)
            scene.scenario.internal.set_squeeze(25.0 + k)
        _step_both(fused, plain, 1)
    assert _plan(fused) is plan and plan.runs == runs + 30
    assert fused.scenario.tank.energy == plain.scenario.tank.energy


def test_reset_binds_the_plan_that_serves_the_first_step(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """QPController.reset prepares the stack and binds its plan without making a
    call: the first step is already the plan's (and its bits are Python's)."""
    fused, plain = _pair(new_grasp_scene)
    plan = _plan(fused)
    assert plan is not None and plan.runs == 0
    _step_both(fused, plain, 1)
    assert _plan(fused) is plan and plan.runs == 1
    assert _plan(plain) is None  # its reset bound one too: dropped once fuse is off


def test_a_prepared_tick_does_not_pass_for_a_computed_one(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """Between reset (which prepares the ticks) and the first step, the impedance's
    spring energy is computed afresh, not read off terms its call has not written."""
    scene = new_grasp_scene()
    impedance = scene.scenario.impedance
    ctx = scene.controller.formulation.context(scene.state, scene.controller.dt)
    assert impedance.ticked(scene.state)  # prepared for this tick, not computed
    impedance.terms[2] = 123.0  # what its call has not written yet: not this tick's
    expected = spring_energy(
        scene.state.T_world_object_homogeneous, impedance.target.homogeneous, impedance.K
    )
    assert impedance.potential_energy(ctx) == expected != 123.0
    scene.run(1)
    assert _plan(scene).runs == 1  # type: ignore[union-attr]
    ctx = scene.controller.formulation.context(scene.state, scene.controller.dt)
    scene.controller.step(scene.state)  # its call writes the terms of this tick
    assert impedance.potential_energy(ctx) == impedance.terms[2]


def test_prepare_binds_nothing_for_a_stack_with_an_item_without_a_tick(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    class Plain(Regularization):
        def add_to(self, ctx, H, g):  # noqa: ANN001, ANN202
            raise AssertionError("prepare must not assemble")

    scene = new_grasp_scene()
    controller = scene.controller
    controller.tasks.append(Plain())
    ctx = controller.formulation.context(scene.state, controller.dt)
    assert controller.formulation.prepare(ctx, controller.tasks, controller.constraints) is None
    controller.formulation.fuse = False
    assert (
        controller.formulation.prepare(ctx, controller.tasks[:-1], controller.constraints) is None
    )


def test_a_changed_setting_binds_a_new_plan(new_grasp_scene: Callable[[], GraspScene]) -> None:
    fused, plain = _pair(new_grasp_scene)
    _step_both(fused, plain, 3)
    first = _plan(fused)
    for scene in (fused, plain):  # a setting the plan holds as a number
        scene.controller.tasks[2].damping_ratio = 0.5  # the posture
    _step_both(fused, plain, 3)
    second = _plan(fused)
    assert second is not None and second is not first
    for scene in (fused, plain):  # a new stiffness: its call reads the request from arrays
        scene.scenario.impedance.set_stiffness(1500.0, 40.0)
    _step_both(fused, plain, 30)
    assert _plan(fused) is second
    K = fused.scenario.impedance.K
    np.testing.assert_array_equal(K, plain.scenario.impedance.K)
    np.testing.assert_array_equal(np.diag(K), [1500.0] * 3 + [40.0] * 3)


def test_a_changed_stack_binds_a_new_plan(new_grasp_scene: Callable[[], GraspScene]) -> None:
    fused, plain = _pair(new_grasp_scene)
    _step_both(fused, plain, 3)
    first = _plan(fused)
    for scene in (fused, plain):
        scene.controller.tasks.append(Regularization(acceleration=1e-4))
    _step_both(fused, plain, 3)
    assert _plan(fused) is not first and _plan(fused) is not None


def test_an_item_without_a_tick_leaves_the_stack_to_python(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    class Plain(Regularization):
        """Its own add_to, below the class that defines the tick."""

        calls = 0

        def add_to(self, ctx, H, g):  # noqa: ANN001, ANN202
            Plain.calls += 1
            super().add_to(ctx, H, g)

    fused, plain = _pair(new_grasp_scene)
    for scene in (fused, plain):
        scene.controller.tasks.append(Plain(acceleration=1e-4))
    _step_both(fused, plain, 5)
    assert _plan(fused) is None and Plain.calls == 10


def test_a_kernel_a_module_cannot_import_is_called_from_python(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    calls = []

    def kernel(H, g):  # noqa: ANN001, ANN202 - a plain Python function
        calls.append(1)

    class Custom(Regularization):
        def tick(self, ctx, H, g):  # noqa: ANN001, ANN202
            return compiled.Tick(((kernel, (H, g)),))

    scene = new_grasp_scene()
    scene.controller.tasks.append(Custom())
    with pytest.warns(RuntimeWarning, match="one by one from Python"):
        scene.run(1)
    scene.run(3)  # the same stack: no second try, no second warning
    assert _plan(scene) is None and len(calls) == 4


def test_settings_count_as_changes_and_outputs_do_not() -> None:
    task = Regularization()
    before = compiled.version()
    task.weights = (1.0, 2.0, 4.0)  # in no plan yet: no plan holds its settings
    assert compiled.version() == before
    compiled.mark_bound([task])
    task.weights = (1.0, 2.0, 3.0)
    assert compiled.version() == before + 1
    compiled.quietly(task, "weights", (1.0, 2.0, 4.0))
    assert compiled.version() == before + 1 and task.weights == (1.0, 2.0, 4.0)

    from wbc.tasks import InternalForce

    squeeze = InternalForce(10.0)
    compiled.mark_bound([squeeze])
    before = compiled.version()
    squeeze.set_squeeze(20.0)  # read by the compiled call from its array
    assert compiled.version() == before and squeeze.squeeze == 20.0


def test_subclass_overrides_decide_the_path() -> None:
    class OwnAddTo(Regularization):
        def add_to(self, ctx, H, g):  # noqa: ANN001, ANN202
            pass

    class OwnTick(OwnAddTo):
        def tick(self, ctx, H, g):  # noqa: ANN001, ANN202
            return None

    assert compiled.uses_tick(Regularization, "tick", ("add_to",))
    assert not compiled.uses_tick(OwnAddTo, "tick", ("add_to",))
    assert compiled.uses_tick(OwnTick, "tick", ("add_to",))


def test_the_cache_directory_follows_the_environment(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WBC_CACHE_DIR", str(tmp_path))
    assert compiled.cache_dir() == tmp_path / "fused"
    assert (tmp_path / "fused").is_dir()


def test_a_fused_function_is_generated_once_per_sequence() -> None:
    spec = (("wbc.kernels.reset_cost", ("b0", "b1", "b2")),)
    packing = (("array", "float64", 2, "C"), ("array", "float64", 1, "C"), ("float",))
    one, two = compiled.fused(spec, packing, 0), compiled.fused(spec, packing, 0)
    assert one is two
    H, g = np.zeros((3, 3)), np.ones(3)
    packed, arguments = compiled._pack((H, g, 2.0))
    assert packed == packing
    assert one(*arguments) == (None,)
    np.testing.assert_array_equal(H, 2.0 * np.eye(3))
    np.testing.assert_array_equal(g, 0.0)


def test_a_plan_packs_arrays_numbers_and_tuples_and_passes_the_rest() -> None:
    """Every kind of bound argument reaches the kernels as it was bound: contiguous
    arrays of either order (written in place), tuples of them, numbers of each
    type, and a strided view, which is passed as it is."""
    F = np.asfortranarray(np.arange(6.0).reshape(2, 3))
    strided = np.arange(12.0)[::2]
    index = np.array([2, 0], dtype=np.int64)
    flags = np.array([True, False])
    bound = (F, (np.ones(2), np.full(3, 2.0)), 1.5, 3, True, strided, index, flags)
    packing, arguments = compiled._pack(bound)
    assert [kind[0] for kind in packing] == [
        "array", "tuple", "float", "int", "bool", "object", "array", "array",
    ]  # fmt: skip
    assert packing[0] == ("array", "float64", 2, "F")
    assert arguments[3] is strided
    out = np.zeros(6)
    plan = compiled.Plan([compiled.Tick(((_probe, (*bound, out)),))], (out,), None)
    assert plan(out) == (3,) and plan.runs == 1
    np.testing.assert_array_equal(out, [5.0, 8.0, 4.5, 1.0, 30.0, 3.0])
    assert F[0, 0] == -1.0  # written in place, through its address


def test_the_controller_keeps_its_safety_contract_with_a_plan(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """A plan's torques still go through the clip and the checks of Controller.step."""
    scene = new_grasp_scene()
    scene.run(3)
    assert _plan(scene) is not None
    controller: QPController = scene.controller
    tau = controller.step(scene.state)
    assert not controller.info.fallback
    assert np.all(np.abs(tau) <= controller.robot.torque_limit)


def test_the_inertia_read_before_the_binding_tick_is_still_computed_every_tick(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    """A term the state had cached when the plan was bound is a call of the plan."""
    fused, plain = _pair(new_grasp_scene)
    for scene in (fused, plain):
        scene.state.object_inertia  # noqa: B018 - cached before the first assembly
    _step_both(fused, plain, 10)
    assert _plan(fused) is not None


def test_a_jacobian_stacked_anew_each_tick_is_not_bound(
    new_grasp_scene: Callable[[], GraspScene],
) -> None:
    from wbc.tasks import Posture

    fused, plain = _pair(new_grasp_scene)
    for scene in (fused, plain):  # the object and the impedance again: a stacked Jacobian
        impedance = scene.scenario.impedance
        scene.controller.tasks[2] = Posture(25.0, null_space_of=[impedance, impedance])
    _step_both(fused, plain, 5)
    assert _plan(fused) is None


@njit(cache=False)
def _probe(F, pair, f, i, flag, strided, index, flags, out):  # noqa: ANN001, ANN202
    """Reads each kind of argument a plan passes (test of _pack)."""
    out[0] = F[1, 2]
    out[1] = pair[0].sum() + pair[1].sum()
    out[2] = f * i
    out[3] = 1.0 if flag else 0.0
    out[4] = strided.sum()
    out[5] = index[0] + (1 if flags[0] else 0)
    F[0, 0] = -1.0
    return i
