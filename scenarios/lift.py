"""Lift: squeeze the box, lift it 0.15 m, carry it around a 5 cm circle, hold.

Run: ``python scenarios/lift.py`` or ``wbc run lift``.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
import pinocchio as pin

from _grasp import GraspScenario
from _requests import Plan
from wbc.log import Log
from wbc.metrics import Metric, at_most, masked_max, windowed
from wbc.scenario import Parameter
from wbc.state import State
from wbc.trajectory import min_jerk
from wbc.world import MujocoWorld


class Lift(GraspScenario):
    name = "lift"
    description = "squeeze, lift 0.15 m, carry along a horizontal circle (one turn), hold"
    parameters = GraspScenario.parameters + (
        Parameter("lift_height", 0.15, "m", "lift height", minimum=0.0, maximum=0.3),
        Parameter(
            "circle_radius", 0.05, "m", "radius of the horizontal circle", minimum=0.0, maximum=0.1
        ),
        Parameter("lift_time", 1.5, "s", "duration of the lift", minimum=0.2, maximum=20.0),
        Parameter("circle_time", 4.0, "s", "duration of the circle", minimum=0.5, maximum=60.0),
        Parameter(
            "yaw",
            0.0,
            "deg",
            "turn of the box about the vertical during the circle (min-jerk)",
            minimum=-180.0,
            maximum=180.0,
        ),
    )
    settle_time = 0.3
    hold_time = 1.0

    @cached_property
    def phases(self) -> dict[str, float]:
        """Start time of each phase [s] (of the parameters, fixed at construction)."""
        p = self.params
        lift = self.squeeze_time
        circle = lift + p["lift_time"] + self.settle_time
        hold = circle + p["circle_time"]
        return {"lift": lift, "circle": circle, "hold": hold, "end": hold + self.hold_time}

    @property
    def default_duration(self) -> float:  # type: ignore[override]
        return self.phases["end"]

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Box position ``(3,)``, twist ``(6,)``, twist derivative ``(6,)`` and
        orientation ``(3, 3)`` targets at ``t`` (world frame): the box turns by
        ``yaw`` about the world's ``z`` along the circle, ``R = R_z(ψ s) R_0``."""
        p, ph = self.params, self.phases
        vel, acc = np.zeros(6), np.zeros(6)
        h, T_lift = p["lift_height"], p["lift_time"]
        s, ds, dds = min_jerk((t - ph["lift"]) / T_lift)
        # math: scalars, once a cycle
        z, vel[2], acc[2] = h * s, h * ds / T_lift, h * dds / T_lift**2
        T = p["circle_time"]
        s, ds, dds = min_jerk((t - ph["circle"]) / T)
        theta, dtheta, ddtheta = 2 * math.pi * s, 2 * math.pi * ds / T, 2 * math.pi * dds / T**2
        r = p["circle_radius"]
        cos, sin = math.cos(theta), math.sin(theta)
        # circle through the start point: centre at p0 - (r, 0)
        x0, y0, z0 = self.initial_object.translation.tolist()  # floats: exact
        pos = np.array((x0 + r * (cos - 1.0), y0 + r * sin, z0 + z))
        vel[0], vel[1] = -r * sin * dtheta, r * cos * dtheta
        acc[0] = -r * (cos * dtheta**2 + sin * ddtheta)
        acc[1] = r * (-sin * dtheta**2 + cos * ddtheta)
        psi = math.radians(p["yaw"])
        vel[5], acc[5] = psi * ds / T, psi * dds / T**2
        c, s_ = math.cos(psi * s), math.sin(psi * s)
        turn = self._turn  # R_z(ψ s), written in place: the call is once a tick
        turn[0, 0], turn[0, 1], turn[1, 0], turn[1, 1] = c, -s_, s_, c
        return pos, vel, acc, turn @ self._initial_rotation

    @cached_property
    def _turn(self) -> np.ndarray:
        return np.eye(3)

    def planned_motion(self, T_world_object: pin.SE3) -> Plan:
        """The reference every 10 ms (:meth:`reference`), for the pre-run checks."""
        t = np.arange(0.0, self.phases["end"] + 1e-9, 0.01)
        samples = [self.reference(float(tk)) for tk in t]
        columns = zip(*samples, strict=True)
        position, twist, acceleration, rotation = (np.array(column) for column in columns)
        return Plan(t, position, rotation, twist, acceleration, np.zeros_like(twist))

    def request_text(self) -> str:
        p = self.params
        if p["yaw"]:
            return f"yaw = {p['yaw']:g} deg"
        return f"lift_height = {p['lift_height']:g} m with circle_radius = {p['circle_radius']:g} m"

    def on_tick(self, t: float, state: State, world: MujocoWorld) -> None:
        self.internal.set_squeeze(self.squeeze_setpoint(t, self.squeeze_time))
        position, velocity, acceleration, rotation = self.reference(t)
        self.set_reference(position, velocity, acceleration, rotation)

    def metrics(self, log: Log) -> list[Metric]:
        t = log["t"]
        ph = self.phases
        lifted = ph["lift"] + self.params["lift_time"]
        hold = t >= lifted
        after_lift = f"the hold after the lift (t >= {lifted:g} s)"
        height_error = np.abs(log["object_position"][:, 2] - log["target_position"][:, 2])
        tracking = np.linalg.norm(log["object_position"] - log["target_position"], axis=1)
        return [
            windowed(
                at_most(
                    "height_error_max",
                    1e3 * masked_max(height_error, hold),
                    2.0,
                    "mm",
                    "largest |z_box - z_target| after the lift (MuJoCo box pose)",
                ),
                hold,
                after_lift,
            ),
            windowed(
                at_most(
                    "tracking_error_max",
                    1e3 * masked_max(tracking, hold),
                    5.0,
                    "mm",
                    "largest box position error after the lift, circle included (MuJoCo)",
                ),
                hold,
                after_lift,
            ),
            *self.grasp_metrics(log, *self.holding(log)),
        ]


SCENARIO = Lift

if __name__ == "__main__":
    from wbc.tools.cli import main

    raise SystemExit(main(["run", __file__, *__import__("sys").argv[1:]]))
