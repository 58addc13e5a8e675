r"""What a box scenario is asked to do, judged before the run (:mod:`wbc.feasibility`).

A :class:`Plan` samples the box's planned motion; :func:`check_request`
refuses, with one line naming the request, a plan that

* **slips**: a set squeeze below what the plan needs even with the full
  friction of the inscribed pyramid and the whole pad (``friction_safety``
  and the pad shrink at 1), the physical limit;
* **exceeds the torques**: the static torques that hold the box along the
  plan (gravity and the pads' wrenches through ``Jᵀ``) above
  :data:`TORQUE_MARGIN` of a joint's limit;
* **is out of reach**: the IK, following the plan, cannot put the pads on
  the box's planned poses (joint limits included; the elbows pushed off
  them by the scenario's ``reach_limit_gain``, :func:`follow_plan`).

``preflight=false`` runs a refused request anyway (a fault injected on
purpose, e.g. ``wbc faults``' torque limits at 0.35x). ``squeeze=auto`` is
resolved here either way: :data:`AUTO_SQUEEZE_MARGIN` times the
smallest squeeze that keeps every pad in the controller's own cone (with
its safety factors) along the plan (:func:`wbc.feasibility.required_squeeze`):
the mass, the friction and the planned accelerations, linear and angular.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wbc.constraints import ContactWrenchCone
from wbc.exceptions import ConfigurationError
from wbc.feasibility import object_wrench, required_squeeze, static_torques
from wbc.grasp import grasp_matrix
from wbc.ik import solve_pad_poses
from wbc.model import RobotModel

if TYPE_CHECKING:
    from _grasp import GraspScenario

#: ``squeeze=auto`` is this times the least squeeze of the controller's cone
#: along the plan: the lift's transient and the soft contact need more than
#: the bare minimum (DESIGN §7: a squeeze barely above ``m g / 2μ`` sags).
AUTO_SQUEEZE_MARGIN = 1.5
#: Share of a joint's torque limit the static torques may use; the rest is
#: for the arms' own acceleration and the impedance's corrections.
TORQUE_MARGIN = 0.9
#: Time between the plan's samples for the IK and torque checks [s].
REACH_STEP = 0.25


@dataclass(frozen=True)
class Plan:
    """Samples of the box's planned motion (world frame, about its origin).

    Attributes:
        t: Times ``(n,)`` [s].
        position: Positions ``(n, 3)`` [m].
        rotation: Orientations ``(n, 3, 3)``.
        twist: ``(ṗ, ω)`` ``(n, 6)`` [m/s, rad/s].
        acceleration: ``(p̈, ω̇)`` ``(n, 6)`` [m/s², rad/s²].
        external: Other wrenches on the box ``(n, 6)`` [N, N·m] (a push).
    """

    t: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    twist: np.ndarray
    acceleration: np.ndarray
    external: np.ndarray

    @classmethod
    def hold(cls, T: pin.SE3, duration: float) -> Plan:
        """The box held still at ``T`` for ``duration`` [s]."""
        t = np.array([0.0, duration])
        z = np.zeros((2, 6))
        return cls(t, np.tile(T.translation, (2, 1)), np.tile(T.rotation, (2, 1, 1)), z, z, z)


@dataclass(frozen=True)
class Request:
    """What :func:`check_request` found: the squeeze the plan needs and the one set.

    Attributes:
        needed: Least squeeze [N] per pad in the controller's cone along the plan.
        squeeze: The squeeze set [N] (``squeeze=auto``: resolved).
        auto: Whether it was ``auto``.
        binding_time: Plan time [s] where ``needed`` binds.
        torque_ratio: Largest static ``|τ| / τ_max`` along the plan (NaN: not
            checked, ``preflight=false``).
        q0: The initial configuration ``(nq,)`` the plan starts from
            (:meth:`~_grasp.GraspScenario.initial_configuration`).
        T_object_pad: Each pad's contact frame in the box frame at ``q0``
            (the IK's targets along ``plan``, :func:`follow_plan`).
        plan: The plan judged (:meth:`~_grasp.GraspScenario.planned_motion` from ``q0``).
        postures: The reach check's IK along ``plan`` (:func:`follow_plan`):
            ``(sample index, q (nq,))`` pairs; empty when the check did not run
            (``preflight=false``). A scenario whose posture follows the plan
            reads them here rather than solving the same IK again.
    """

    needed: float
    squeeze: float
    auto: bool
    binding_time: float
    torque_ratio: float
    q0: np.ndarray
    T_object_pad: tuple[pin.SE3, ...]
    plan: Plan
    postures: tuple[tuple[int, np.ndarray], ...] = ()

    def line(self) -> str:
        """One line for the run header."""
        how = "auto" if self.auto else "set"
        checked = (
            f"static torques up to {100 * self.torque_ratio:.0f} % of the limits"
            if np.isfinite(self.torque_ratio)
            else "pre-run checks off (preflight=false)"
        )
        return (
            f"squeeze {self.squeeze:.3g} N per pad ({how}; the plan needs {self.needed:.3g} N "
            f"at t = {self.binding_time:.3g} s in the controller's cone); {checked}"
        )


def check_request(scenario: GraspScenario) -> Request:
    """Judge ``scenario``'s plan (module docstring); resolve ``squeeze=auto`` in its params.

    Raises:
        ConfigurationError: If the plan slips, exceeds the torques or is out of
            reach (one line naming the request), or ``auto`` exceeds the squeeze range.
    """
    p = scenario.params
    robot = scenario.build_robot()
    q0 = scenario.initial_configuration(robot)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q0)
    T_object = data.oMf[robot.object_frame_id].copy()
    # the schedule's origin until setup() reads it from the world (the same pose)
    scenario.set_initial_object(T_object)
    pads = robot.pads
    T_object_pad = tuple(T_object.actInv(data.oMf[pad.frame_id]) for pad in pads)
    plan = scenario.planned_motion(T_object)
    inertia = model.inertias[model.frames[robot.object_frame_id].parentJoint]
    samples = zip(plan.rotation, plan.twist, plan.acceleration, plan.external, strict=True)
    wrenches = np.array(
        [
            object_wrench(inertia.mass, inertia.inertia, R, v[3:], a, f, lever=inertia.lever)
            for R, v, a, f in samples
        ]
    )
    G = grasp_matrix([(T.rotation, T.translation) for T in T_object_pad])

    def squeeze_in(cone: ContactWrenchCone) -> tuple[float, float]:
        need = required_squeeze(
            G, wrenches, [cone.matrix(pad.half_length, pad.half_width) for pad in pads]
        )
        return max(need.force, 0.0), float(plan.t[need.sample])

    controller_cone = ContactWrenchCone(
        p["object_friction"], friction_safety=p["friction_safety"], model=p["cone_model"]
    )
    needed, when = squeeze_in(controller_cone)
    full_cone = ContactWrenchCone(p["object_friction"], friction_safety=1.0, pad_shrink=1.0)
    limit, limit_when = squeeze_in(full_cone)
    auto = p["squeeze"] == "auto"
    top = next(q for q in scenario.parameters if q.name == "squeeze").maximum
    if auto:
        squeeze = AUTO_SQUEEZE_MARGIN * needed
        if top is not None and squeeze > top:
            raise ConfigurationError(
                f"squeeze = auto needs {squeeze:.3g} N per pad ({AUTO_SQUEEZE_MARGIN:g} x "
                f"{needed:.3g} N at t = {when:.3g} s) for object_mass = {p['object_mass']:g} kg "
                f"and object_friction = {p['object_friction']:g}, above the {top:g} N maximum"
            )
        p["squeeze"] = squeeze
    squeeze = float(p["squeeze"])
    if not p["preflight"]:  # run it anyway (a fault injected on purpose)
        return Request(needed, squeeze, auto, when, float("nan"), q0, T_object_pad, plan)
    if squeeze < limit:
        raise ConfigurationError(
            f"squeeze = {squeeze:.3g} N cannot hold the box: with mass {p['object_mass']:.3g} kg "
            f"and friction {p['object_friction']:.3g} the plan needs at least {limit:.3g} N "
            f"per pad at t = {limit_when:.3g} s, even with the full friction cone"
        )
    ratio, postures = _check_torques_and_reach(
        scenario, robot, q0, T_object_pad, plan, G, wrenches, squeeze
    )
    return Request(needed, squeeze, auto, when, ratio, q0, T_object_pad, plan, postures)


def follow_plan(
    scenario: GraspScenario,
    robot: RobotModel,
    q0: np.ndarray,
    T_object_pad: Sequence[pin.SE3],
    plan: Plan,
) -> Iterator[tuple[int, np.ndarray]]:
    """The IK along ``plan`` every :data:`REACH_STEP` (and at its last sample),
    each warm-started from the last, from the grasp ``q0``: the sample index
    and the configuration ``(nq,)`` that puts the pads on their contact frames
    ``T_object_pad`` of the box there. The IK pushes the elbows away from the
    joint limits by the scenario's ``reach_limit_gain``
    (:func:`wbc.ik.solve_pad_poses`).

    Raises:
        ConfigurationError: Out of reach at a sample (its plan time named).
    """
    cm = robot.coordinates
    q = q0.copy()
    last = -np.inf
    for k, t in enumerate(plan.t):
        if t - last < REACH_STEP - 1e-9 and k != len(plan.t) - 1:
            continue
        last = t
        T = pin.SE3(plan.rotation[k], plan.position[k])
        q[cm.object_q_pin : cm.object_q_pin + 7] = pin.SE3ToXYZQUAT(T)
        targets = {pad.name: T * T_pad for pad, T_pad in zip(robot.pads, T_object_pad, strict=True)}
        try:
            q = solve_pad_poses(robot, targets, q, limit_gain=scenario.reach_limit_gain)
        except ConfigurationError as exc:
            raise ConfigurationError(
                f"{scenario.request_text()} is out of reach: at t = {t:.3g} s of the plan the "
                f"pads cannot be put on the box ({exc})"
            ) from None
        yield k, q.copy()


def _check_torques_and_reach(
    scenario: GraspScenario,
    robot: RobotModel,
    q0: np.ndarray,
    T_object_pad: Sequence[pin.SE3],
    plan: Plan,
    G: np.ndarray,
    wrenches: np.ndarray,
    squeeze: float,
) -> tuple[float, tuple[tuple[int, np.ndarray], ...]]:
    """IK and static torques on samples of ``plan`` every :data:`REACH_STEP`: the
    largest ``|τ| / τ_max``, and the IK's ``(sample index, q)`` pairs.

    The IK follows the plan, each sample warm-started from the last, as the
    arms move: a solution on another branch of the IK does not count (the
    controller would have to jump to it). Measured in ``lift``: a 40° yaw is
    accepted and runs with every metric met; 45° is refused here, and run
    anyway (``preflight=false``) the box falls behind its target and the QP
    falls back. In ``pick_place``, whose posture follows this IK with the
    elbows pushed off the limits (``reach_limit_gain``): −90° from a box
    turned +45° is accepted and runs with every metric met; −95° is refused.
    The pads stay on their contact frames along the plan, so a
    contact wrench of ``λ = G⁺ w + s e_z`` is also the pad's LOCAL wrench.

    Raises:
        ConfigurationError: Out of reach, or over :data:`TORQUE_MARGIN` of a limit.
    """
    p = scenario.params
    pads = robot.pads
    limit = robot.torque_limit * p["torque_limit_scale"]
    names = [robot.mj_model.actuator(int(a)).name for a in robot.actuator_ids]
    lam0 = (np.linalg.pinv(G) @ wrenches.T).T.reshape(len(wrenches), len(pads), 6)
    lam0[:, :, 2] += squeeze
    frames = [pad.frame_id for pad in pads]
    worst = 0.0
    postures = []
    for k, q in follow_plan(scenario, robot, q0, T_object_pad, plan):
        postures.append((k, q))
        t = plan.t[k]
        tau = static_torques(robot, q, frames, lam0[k])
        ratio = np.abs(tau) / limit
        j = int(np.argmax(ratio))
        worst = max(worst, float(ratio[j]))
        if ratio[j] > TORQUE_MARGIN:
            joint = f"actuator {names[j]!r}"
            raise ConfigurationError(
                f"object_mass = {p['object_mass']:g} kg with squeeze {squeeze:.3g} N needs "
                f"{abs(tau[j]):.3g} N·m at {joint} at t = {t:.3g} s of the plan "
                f"({scenario.request_text()}), over {TORQUE_MARGIN:g} x its "
                f"{limit[j]:.3g} N·m limit"
            )
    return worst, tuple(postures)
