"""Force feedback from the pads' F/T sensors (issue 20, item 3).

Unit level: the load compensation turns MuJoCo's raw sensor readings into
the wrenches MuJoCo's contacts apply; the PI law cancels a constant
mismatch and its integral stays bounded when the QP cannot follow; bad
settings are refused by name. System level: pushes of 20 N and 0.6 N·m at
500 and 2000 N/m keep every pad's measured centre of pressure within 0.8 of
its half-size and the measured cone margin ≥ 0.2 with feedback, and the
rendered stiffness within 5 % / 10 %; without feedback the pads tip.
Everything is judged on MuJoCo's contact forces and poses.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.force_control import InternalWrenchFeedback
from wbc.grasp import grasp_matrix, internal_wrench_basis
from wbc.log import Log
from wbc.model import RobotModel
from wbc.pad_load import PadLoadCompensation, pad_inertials
from wbc.scenario import RunResult, load_scenario

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
PUSH = dict(push_force=20.0, push_torque=0.6)


def centre_of_pressure_ratio(log: Log, robot_pads: list) -> np.ndarray:
    """Per cycle and pad, the measured CoP over the pad half-size (largest axis), ``(N, k)``.

    ``CoP = (−m_y, m_x) / f_z`` in the contact frame (MuJoCo contact forces);
    ``inf`` where the pad does not press (``f_z ≤ 0``).
    """
    w = log["wrench_measured"]
    X = np.array([p.half_length for p in robot_pads])
    Y = np.array([p.half_width for p in robot_pads])
    fz = w[..., 2]
    pressing = fz > 0.0
    safe = np.where(pressing, fz, 1.0)
    ratio = np.maximum(np.abs(w[..., 4] / safe) / X, np.abs(w[..., 3] / safe) / Y)
    return np.where(pressing, ratio, np.inf)  # a pad that does not press has no CoP


# ---------------------------------------------------------------- compensation


def test_compensated_readings_are_mujoco_contact_wrenches(new_grasp_scene) -> None:
    """Held at rest, then pushed: the compensated F/T readings match the wrenches of
    MuJoCo's contacts, while the raw readings differ by the pad's weight."""
    scene = new_grasp_scene()
    world, state, controller = scene.world, scene.state, scene.controller
    compensation = PadLoadCompensation(scene.robot)
    weight = compensation.inertials[0].mass * np.linalg.norm(world.model.opt.gravity)
    at_rest, raw_error = [], []
    for k in range(400):
        world.set_object_wrench(np.array([10.0 if k >= 300 else 0.0, 0, 0]), np.zeros(3))
        world.write(controller.step(state))
        world.advance()
        m = world.read()
        q, v = scene.scenario.object_state.estimate(m, state.grasp)
        state.update(q, v, world.time, pad_wrenches=m.wrenches)
        controller.after_step(state)
        estimate = compensation.update(state)
        truth = world.contact_wrenches(state)
        if 250 <= k < 300:  # settled hold
            at_rest.append(np.abs(estimate - truth).max(axis=0))
            raw_error.append(np.linalg.norm(m.wrenches[:, :3] - truth[:, :3], axis=1))
        if k == 399:  # 0.1 s into a 10 N push: the pads accelerate
            pushed = np.abs(estimate - truth).max(axis=0)
    at_rest = np.max(at_rest, axis=0)
    # the only difference at rest is the finite-difference acceleration (~1e-4 m/s²
    # on 0.1 kg) and the sub-millimetre offset of the contact frame from the pad site
    assert at_rest[:3].max() < 1e-3, at_rest
    assert at_rest[3:].max() < 1e-4, at_rest
    # raw: off by the pad's weight m g (0.98 N), which the compensation removes
    np.testing.assert_allclose(np.array(raw_error), weight, rtol=1e-3)
    # pushed: well below the 0.98 N the raw reading is off by
    assert pushed[:3].max() < 0.1 * weight, pushed


def test_pad_inertials_are_the_mjcf_pad_bodies(robot: RobotModel) -> None:
    m = robot.mj_model
    for pad, inertial in zip(robot.pads, pad_inertials(robot), strict=True):
        body = m.body(f"{pad.name}_pad_body").id
        assert inertial.mass == pytest.approx(m.body_mass[body], rel=1e-12)
        np.testing.assert_allclose(
            np.sort(np.linalg.eigvalsh(inertial.inertia)), np.sort(m.body_inertia[body]), rtol=1e-9
        )


def test_a_pad_without_sensor_is_refused_by_name() -> None:
    arm = RobotModel.from_mjcf(ASSETS / "panda.xml", pads=("hand",), object_body=None)
    with pytest.raises(ConfigurationError, match="pad 'hand' has no force-torque sensor pair"):
        PadLoadCompensation(arm)


# ---------------------------------------------------------------- PI law


class _Pads:
    """Stands in for the compensation: the pads apply the plan plus a fixed mismatch."""

    def __init__(self, mismatch: np.ndarray) -> None:
        self.mismatch = mismatch
        self.planned = np.zeros_like(mismatch)

    def update(self, state: object) -> np.ndarray:
        return self.planned + self.mismatch


def _grasp_rows() -> np.ndarray:
    """Internal basis ``R`` of two facing contacts 0.2 m apart (the box scenarios')."""
    R_left = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    R_right = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    G = grasp_matrix([(R_left, np.array([0, 0.1, 0])), (R_right, np.array([0, -0.1, 0]))])
    basis = internal_wrench_basis(G)
    return np.vstack([basis.squeeze, basis.rest.T])


def _run_loop(
    feedback: InternalWrenchFeedback, pads: _Pads, rows: np.ndarray, r_d: np.ndarray, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """The QP realises ``λ = Rᵀ r_ref`` (clipped by ``pads.clip``), the pads apply
    ``λ + δ``; returns the internal wrenches measured and the integral per step."""
    state = SimpleNamespace(t=0.0, grasp=("left", "right"))
    measured, integral = [], []
    for k in range(steps):
        state.t = 1e-3 * k
        feedback.update(state, rows, pads.planned if k else None)  # type: ignore[arg-type]
        r_ref = feedback.reference(r_d, rows)
        plan = rows.T @ r_ref
        clip = getattr(pads, "clip", None)
        if clip is not None:
            plan = np.clip(plan, -clip, clip)
        pads.planned = plan.reshape(2, 6)
        measured.append(rows @ (pads.planned + pads.mismatch).reshape(-1))
        integral.append(feedback._integral.copy())
    return np.array(measured), np.array(integral)


def test_pi_cancels_a_constant_internal_mismatch() -> None:
    rows = _grasp_rows()
    r_d = np.zeros(rows.shape[0])
    r_d[0] = 30.0 * np.sqrt(2.0)  # 30 N squeeze: ŝᵀn = √2
    mismatch = np.zeros((2, 6))
    mismatch[0, 3], mismatch[1, 4] = -1.2, 1.3  # opposing pad moments [N·m]
    mismatch[:, 2] = -3.0  # both pads 3 N softer than planned
    mismatch_internal = rows @ mismatch.reshape(-1)
    feedback = InternalWrenchFeedback(_Pads(mismatch))  # type: ignore[arg-type]
    pads = feedback.compensation
    measured, _ = _run_loop(feedback, pads, rows, r_d, 200)  # type: ignore[arg-type]
    # open loop the pads would apply r_d + Rδ; the loop removes it to round-off
    np.testing.assert_allclose(measured[0], r_d + mismatch_internal, atol=1e-12)
    np.testing.assert_allclose(measured[-1], r_d, atol=1e-9 * np.abs(mismatch_internal).max())
    # the discrete loop e_{k+1} = (1 − K_I dt) e_k − K_P (e_k − e_{k−1}) contracts:
    # after 50 ms the error is below 1e-3 of the mismatch
    k50 = 50
    assert np.abs(measured[k50] - r_d).max() < 1e-3 * np.abs(mismatch_internal).max()


def test_integral_stays_bounded_when_the_qp_cannot_follow() -> None:
    """Back-calculation: a QP that realises at most 0.5 per component leaves the
    integral at a fixed point instead of winding up."""
    rows = _grasp_rows()
    r_d = np.zeros(rows.shape[0])
    r_d[0] = 0.5 * np.sqrt(2.0)  # 0.5 N a pad: a squeeze the clipped QP can realise
    mismatch = np.zeros((2, 6))
    mismatch[0, 3], mismatch[1, 4] = -2.0, 2.0
    feedback = InternalWrenchFeedback(_Pads(mismatch), contact_force=0.1)  # type: ignore[arg-type]
    pads = feedback.compensation
    pads.clip = 0.5  # type: ignore[attr-defined]
    _, integral = _run_loop(feedback, pads, rows, r_d, 2000)  # type: ignore[arg-type]
    growth = np.abs(integral[-1] - integral[-1000]).max()
    assert growth < 1e-9 * np.abs(integral[-1]).max(), (growth, integral[-1])
    # the correction saturates in wrench space (force_limit, moment_limit)
    limited = InternalWrenchFeedback(_Pads(mismatch), moment_limit=0.3, contact_force=0.0)  # type: ignore[arg-type]
    _run_loop(limited, limited.compensation, rows, r_d, 500)  # type: ignore[arg-type]
    correction = (rows.T @ limited.correction).reshape(2, 6)
    assert np.abs(correction[:, 3:]).max() <= 0.3 + 1e-12


def test_loop_pauses_out_of_contact() -> None:
    """A pad pressing with less than ``contact_force`` pauses the loop: no
    integration, no proportional part (seed 002: force control without contact
    accelerates the robot from nothing)."""
    rows = _grasp_rows()
    r_d = np.zeros(rows.shape[0])
    r_d[0] = np.sqrt(2.0)  # 1 N a pad
    mismatch = np.zeros((2, 6))
    mismatch[:, 2] = 1.0  # the pads press 2 N
    mismatch[0, 3] = 0.02
    feedback = InternalWrenchFeedback(_Pads(mismatch), contact_force=5.0)  # type: ignore[arg-type]
    measured, integral = _run_loop(feedback, feedback.compensation, rows, r_d, 50)  # type: ignore[arg-type]
    assert not integral.any()
    assert not feedback.correction.any()
    np.testing.assert_allclose(measured[-1], r_d + rows @ mismatch.reshape(-1), atol=1e-14)
    # in contact (1 N above a 0.5 N threshold) the same mismatch is cancelled
    active = InternalWrenchFeedback(_Pads(mismatch), contact_force=0.5)  # type: ignore[arg-type]
    measured, _ = _run_loop(active, active.compensation, rows, r_d, 200)  # type: ignore[arg-type]
    assert np.abs(measured[-1] - r_d).max() < 1e-9


@pytest.mark.parametrize(
    ("keyword", "value", "match"),
    [
        ("proportional_gain", 1.0, r"proportional_gain = 1.0 - is outside \[0, 1\) -"),
        ("integral_gain", -1.0, r"integral_gain = -1.0 1/s is outside \[0, 1000\] 1/s"),
        ("tracking_time", 0.0, r"tracking_time = 0.0 s is outside \(0, 10\] s"),
        ("moment_limit", float("nan"), r"moment_limit = nan N·m is outside"),
        ("mismatch_filter", 2.0, r"mismatch_filter = 2.0 s is outside \[0, 1\] s"),
        ("contact_force", -1.0, r"contact_force = -1.0 N is outside \[0, inf\) N"),
    ],
)
def test_bad_gains_are_refused_by_name(keyword: str, value: float, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        InternalWrenchFeedback(_Pads(np.zeros((2, 6))), **{keyword: value})  # type: ignore[arg-type]


def test_bad_compensation_settings_are_refused(robot: RobotModel) -> None:
    with pytest.raises(ConfigurationError, match=r"acceleration_filter = -1.0 s is outside"):
        PadLoadCompensation(robot, acceleration_filter=-1.0)


def test_force_feedback_needs_the_qp() -> None:
    with pytest.raises(ConfigurationError, match="force_feedback = true needs controller = qp"):
        load_scenario("push")(force_feedback=True, controller="constrained_osc")


# ---------------------------------------------------------------- system


def _push(stiffness: float, feedback: bool, **sensing: float) -> tuple[RunResult, object]:
    scenario = load_scenario("push")(
        **PUSH, stiffness_translational=stiffness, force_feedback=feedback, **sensing
    )
    return scenario.run(), scenario


@pytest.mark.parametrize("stiffness", [500.0, 2000.0])
def test_feedback_keeps_the_pads_flat_under_a_20_n_push(stiffness: float, robot) -> None:
    result, scenario = _push(stiffness, True)
    log = result.log
    hold = log["t"] >= scenario.squeeze_time  # type: ignore[attr-defined]
    cop = centre_of_pressure_ratio(log, robot.pads)[hold]
    margin = scenario.measured(log)["cone_margin"][hold]  # type: ignore[attr-defined]
    assert cop.max() <= 0.8, cop.max()
    assert margin.min() >= 0.2, margin.min()
    metrics = {m.name: m for m in result.metrics}
    for name in ("stiffness_translational", "stiffness_rotational", "cone_margin_min"):
        assert metrics[name].ok, metrics[name]
    # the loop works on the measured wrenches: the QP plans what cancels the
    # mismatch, so its plan and MuJoCo's wrenches differ under the push
    end_of_push = scenario.phases["force"] + scenario.params["push_time"]  # type: ignore[attr-defined]
    end = np.searchsorted(log["t"], end_of_push - 0.1)
    planned, measured = log["wrench_qp"][end], log["wrench_measured"][end]
    assert np.abs(measured[:, 3:5]).max() < 0.1 * np.abs(planned[:, 3:5]).max()


def test_without_feedback_the_same_push_tips_the_pads(robot) -> None:
    # open loop: no F/T at all (the grip reflex's extra squeeze would render the stiffness)
    result, scenario = _push(500.0, False, grip_reflex=False)
    log = result.log
    hold = log["t"] >= scenario.squeeze_time  # type: ignore[attr-defined]
    cop = centre_of_pressure_ratio(log, robot.pads)[hold]
    # open loop the opposing pad moments reach the pad's edge (measured 1.004)
    assert cop.max() > 0.99, cop.max()
    assert not {m.name: m for m in result.metrics}["stiffness_translational"].ok


def test_feedback_tolerates_a_noisy_delayed_sensor(robot) -> None:
    """2 ms of sensor delay and 1 N (0.02 N·m) of F/T noise: the loop stays stable,
    the pads flat and the stiffness rendered (measured: CoP 0.62, cone margin 0.21)."""
    result, scenario = _push(1000.0, True, sensor_delay=2, ft_noise=1.0)
    log = result.log
    hold = log["t"] >= scenario.squeeze_time  # type: ignore[attr-defined]
    assert centre_of_pressure_ratio(log, robot.pads)[hold].max() <= 0.8
    assert scenario.measured(log)["cone_margin"][hold].min() > 0.0  # type: ignore[attr-defined]
    metrics = {m.name: m for m in result.metrics}
    for name in ("stiffness_translational", "stiffness_rotational", "slip_max"):
        assert metrics[name].ok, metrics[name]
