"""Reach: one arm, no object; its pad follows a 5 cm horizontal circle.

A pad pose task, a null-space posture and torque limits: the smallest QP of
the project (7 variables), used by ``wbc bench`` for its scaling table.

Run: ``python scenarios/reach.py`` or ``wbc run reach``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc.constraints import TorqueLimits
from wbc.controller import Controller, QPController
from wbc.estimation import ObjectEstimator
from wbc.log import Log
from wbc.metrics import Metric, at_most, controller_metrics, masked_max, windowed
from wbc.model import RobotModel
from wbc.scenario import Parameter, Scenario
from wbc.solvers import Solver
from wbc.state import State
from wbc.tasks import PadPose, Posture, Regularization
from wbc.world import MujocoWorld

ASSET = Path(__file__).resolve().parent / "assets" / "panda.xml"


class Reach(Scenario):
    name = "reach"
    description = "single arm, no object: the pad follows a horizontal circle"
    parameters = (
        Parameter("radius", 0.05, "m", "radius of the circle", minimum=0.0, maximum=0.15),
        Parameter("period", 2.0, "s", "time of one turn", minimum=0.5, maximum=60.0),
        Parameter(
            "stiffness", 100.0, "1/s²", "pad pose gain (unit inertia)", minimum=1e-6, maximum=2500.0
        ),
        Parameter("damping_ratio", 1.0, "-", "pad pose damping ratio", minimum=0.0, maximum=10.0),
        Parameter("control_rate", 1000.0, "Hz", "control rate", minimum=10.0, maximum=1000.0),
    )
    default_duration = 4.0
    #: The tracking metric ignores the first half turn (start transient).
    settle_time = 1.0

    def setup(self, *, solver: str | Solver, seed: int) -> tuple[MujocoWorld, State, Controller]:
        p = self.params
        robot = RobotModel.from_mjcf(ASSET, pads=("hand",), object_body=None)
        world = MujocoWorld(robot, control_dt=1.0 / p["control_rate"])
        world.reset_keyframe("home")
        state = State(robot)
        state.update(*ObjectEstimator(robot).estimate(world.read()))
        self.pad = PadPose("hand", stiffness=p["stiffness"], damping_ratio=p["damping_ratio"])
        controller = QPController(
            robot,
            [self.pad, Posture(25.0, null_space_of=[self.pad]), Regularization()],
            [TorqueLimits()],
            solver=solver,
            dt=1.0 / p["control_rate"],
        )
        self.start = state.T_world_pad[0].copy()
        return world, state, controller

    def reference(self, t: float) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
        """Pad pose, twist and twist derivative (world-aligned) at ``t``."""
        r, w = self.params["radius"], 2 * np.pi / self.params["period"]
        c, s = np.cos(w * t), np.sin(w * t)
        target = pin.SE3(self.start.rotation, self.start.translation + r * np.array([c - 1, s, 0]))
        velocity = r * w * np.array([-s, c, 0.0, 0.0, 0.0, 0.0])
        acceleration = -r * w**2 * np.array([c, s, 0.0, 0.0, 0.0, 0.0])
        return target, velocity, acceleration

    def on_tick(self, t: float, state: State, world: MujocoWorld) -> None:
        self.pad.set_target(*self.reference(t))

    def record(self, t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        assert self.pad.target is not None
        return dict(
            pad_position=world.pad_pose(0).translation,
            target_position=self.pad.target.translation,
        )

    def metrics(self, log: Log) -> list[Metric]:
        error = np.linalg.norm(log["pad_position"] - log["target_position"], axis=1)
        settled = log["t"] >= self.settle_time
        return [
            windowed(
                at_most(
                    "tracking_error_max",
                    1e3 * masked_max(error, settled),
                    1.0,
                    "mm",
                    "largest pad position error after the first second (MuJoCo site pose)",
                ),
                settled,
                f"the settled part (t >= {self.settle_time:g} s)",
            ),
            *controller_metrics(log),
        ]


SCENARIO = Reach

if __name__ == "__main__":
    from wbc.tools.cli import main

    raise SystemExit(main(["run", __file__, *__import__("sys").argv[1:]]))
