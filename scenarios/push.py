"""Push: hold the box still in the air, push it with 10 N, then twist it with 0.3 N·m.

The rendered stiffness is the applied force over the steady displacement
(MuJoCo box pose); it must equal the commanded object stiffness.

Run: ``python scenarios/push.py`` or ``wbc run push``.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import pinocchio as pin

from _grasp import GraspScenario
from _requests import Plan
from wbc.log import Log
from wbc.metrics import Metric, not_applicable, windowed, within
from wbc.monitor import MonitorSettings
from wbc.scenario import Parameter
from wbc.state import State
from wbc.trajectory import min_jerk
from wbc.world import MujocoWorld


class Push(GraspScenario):
    name = "push"
    description = (
        "hold the box 0.1 m above the table; 10 N push for 2 s, then 0.3 N·m twist for 2 s"
    )
    parameters = GraspScenario.parameters + (
        Parameter(
            "push_force",
            10.0,
            "N",
            "horizontal force on the box (world x)",
            minimum=0.0,
            maximum=50.0,
        ),
        Parameter(
            "push_torque", 0.3, "N·m", "torque on the box about world z", minimum=0.0, maximum=2.0
        ),
        Parameter("push_time", 2.0, "s", "duration of each push", minimum=0.5, maximum=20.0),
        Parameter(
            "hold_height", 0.1, "m", "height the box is lifted to first", minimum=0.02, maximum=0.3
        ),
        Parameter(
            "stiffen_to",
            0.0,
            "N/m",
            "if > 0: raise the translational stiffness to this "
            "value 1 s into the push (a non-passive action the tank must gate)",
            minimum=0.0,
            maximum=1e4,
        ),
    )
    lift_time = 1.0
    settle_time = 0.5
    release_time = 1.0
    #: The steady displacement is averaged over the last part of each push [s].
    steady_window = 0.5

    @cached_property
    def phases(self) -> dict[str, float]:
        """Start time of each phase [s] (of the parameters, fixed at construction)."""
        p = self.params
        force = self.squeeze_time + self.lift_time + self.settle_time
        torque = force + p["push_time"] + self.release_time
        return {
            "force": force,
            "torque": torque,
            "end": torque + p["push_time"] + self.release_time,
        }

    @property
    def default_duration(self) -> float:  # type: ignore[override]
        return self.phases["end"]

    def on_tick(self, t: float, state: State, world: MujocoWorld) -> None:
        p, ph = self.params, self.phases
        self.internal.set_squeeze(self.squeeze_setpoint(t, self.squeeze_time))
        h, T = p["hold_height"], self.lift_time
        s, ds, dds = min_jerk((t - self.squeeze_time) / T)
        vel, acc = np.zeros(6), np.zeros(6)
        vel[2], acc[2] = h * ds / T, h * dds / T**2
        self.set_reference(self.initial_object.translation + (0.0, 0.0, h * s), vel, acc)
        if p["stiffen_to"] > 0 and t >= ph["force"] + 1.0:
            self.impedance.set_stiffness(translational=p["stiffen_to"])
        force = p["push_force"] if ph["force"] <= t < ph["force"] + p["push_time"] else 0.0
        torque = p["push_torque"] if ph["torque"] <= t < ph["torque"] + p["push_time"] else 0.0
        self.push(world, np.array([force, 0.0, 0.0]), np.array([0.0, 0.0, torque]))

    def planned_motion(self, T_world_object: pin.SE3) -> Plan:
        """The lift, then the push force and twist, every 10 ms (pre-run checks)."""
        p, ph = self.params, self.phases
        t = np.arange(0.0, ph["end"] + 1e-9, 0.01)
        n = len(t)
        position = np.tile(T_world_object.translation, (n, 1))
        twist, acceleration, external = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        h, T = p["hold_height"], self.lift_time
        for k, tk in enumerate(t):
            s, ds, dds = min_jerk((tk - self.squeeze_time) / T)
            position[k, 2] += h * s
            twist[k, 2], acceleration[k, 2] = h * ds / T, h * dds / T**2
        pushed = (t >= ph["force"]) & (t < ph["force"] + p["push_time"])
        twisted = (t >= ph["torque"]) & (t < ph["torque"] + p["push_time"])
        external[pushed, 0] = p["push_force"]
        external[twisted, 5] = p["push_torque"]
        rotation = np.tile(T_world_object.rotation, (n, 1, 1))
        return Plan(t, position, rotation, twist, acceleration, external)

    def request_text(self) -> str:
        p = self.params
        return f"push_force = {p['push_force']:g} N, push_torque = {p['push_torque']:g} N·m"

    def monitor_settings(self) -> MonitorSettings:
        """The push moves the box by ``F / K`` on purpose: the target tolerances
        add that compliance (position [m], rotation [rad]) to the defaults."""
        p = self.params
        settings = MonitorSettings()
        settings.position_tolerance += p["push_force"] / p["stiffness_translational"]
        settings.rotation_tolerance += p["push_torque"] / p["stiffness_rotational"]
        return settings

    def _windows(
        self, t: np.ndarray, start: float
    ) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """Masks of the steady window before a load starting at ``start`` [s] and at
        the end of it (``None`` for both if the run misses either), and their times
        for a reason."""
        w, T = self.steady_window, self.params["push_time"]
        before = (t >= start - w) & (t < start)
        during = (t >= start + T - w) & (t < start + T)
        times = f"{start - w:g} to {start:g} s, {start + T - w:g} to {start + T:g} s"
        return (before, during, times) if before.any() and during.any() else (None, None, times)

    def metrics(self, log: Log) -> list[Metric]:
        """Rendered stiffnesses (applied load over steady displacement), then the
        grasp metrics. A stiffness whose load is 0 (``push_force=0``,
        ``push_torque=0``) renders no displacement to divide by: it is not
        applicable (:func:`wbc.metrics.not_applicable`), not failed; so is one
        whose steady windows the run does not reach (:func:`wbc.metrics.windowed`)."""
        p, ph = self.params, self.phases
        t = log["t"]
        metrics = []
        if p["stiffen_to"] == 0:  # a stiffened push has no one commanded stiffness
            before, during, times = self._windows(t, ph["force"])
            x = log["object_position"][:, 0]
            dx = None if before is None else float(np.mean(x[during]) - np.mean(x[before]))
            metrics.append(
                _rendered_stiffness(
                    "stiffness_translational",
                    load=p["push_force"],
                    displacement=dx,
                    commanded=p["stiffness_translational"],
                    rel_tol=0.05,
                    unit="N/m",
                    what="push force / steady box displacement (MuJoCo pose)",
                    unloaded="push_force = 0 N: no push",
                    window=f"one of the steady windows of the push ({times})",
                )
            )
        before, during, times = self._windows(t, ph["torque"])
        rot = log["object_rotation"]
        angle = None
        if before is not None:
            R0 = rot[before][-1]
            angle = float(np.mean([pin.log3(R0.T @ R)[2] for R in rot[during]]))
        metrics.append(
            _rendered_stiffness(
                "stiffness_rotational",
                load=p["push_torque"],
                displacement=angle,
                commanded=p["stiffness_rotational"],
                rel_tol=0.10,
                unit="N·m/rad",
                what="push torque / steady box rotation (MuJoCo pose)",
                unloaded="push_torque = 0 N·m: no twist",
                window=f"one of the steady windows of the twist ({times})",
            )
        )
        return metrics + self.grasp_metrics(log, *self.holding(log))


def _rendered_stiffness(
    name: str,
    *,
    load: float,
    displacement: float | None,
    commanded: float,
    rel_tol: float,
    unit: str,
    what: str,
    unloaded: str,
    window: str,
) -> Metric:
    """``load / displacement`` within ``rel_tol`` of ``commanded`` (inf for no
    displacement); not applicable, for ``unloaded``, at no load, and for the
    ``window`` the run has no cycle in when there is no ``displacement``
    (``None``, :func:`wbc.metrics.windowed`)."""
    if displacement is None:
        stiffness = np.nan
    elif displacement:
        stiffness = load / displacement
    else:
        stiffness = np.inf
    metric = within(name, stiffness, commanded, rel_tol, unit, what)
    if load == 0:
        return not_applicable(metric, unloaded, description=what)
    return windowed(metric, displacement is not None, window)


SCENARIO = Push

if __name__ == "__main__":
    from wbc.tools.cli import main

    raise SystemExit(main(["run", __file__, *__import__("sys").argv[1:]]))
