"""Bring your own robot: a UR5 by name beside an xArm7 from its URDF, turned and offset.

The lift scenario with these arms; every metric is measured in MuJoCo. Run
``python examples/own_robot.py`` (the named robots need ``pip install -e ".[robots]"``).
"""

from wbc.robots import robot_path
from wbc.scenario import load_scenario
from wbc.setup import Arm, PadMount

URDF = robot_path("xarm7")  # or any URDF or MJCF file of yours


class MixedLift(load_scenario("lift")):
    def arms(self):  # files or names of `wbc list`, bases as (xyz [m], rpy [rad])
        return [
            Arm("ur5", "left_", base=((0.0, 0.45, 0.0), (0.0, 0.0, 0.0))),
            Arm(URDF, "right_", base=((0.05, -0.45, 0.05), (-0.2, 0.0, 1.5708)),
                flange="link_eef", pads=[PadMount("right", position=(0.0, 0.0, 0.05))]),
        ]  # fmt: skip


if __name__ == "__main__":
    for m in MixedLift().run().metrics:
        print(f"{m.name:<20} {m.value:10.4g} {m.unit:<4} {'ok' if m.ok else 'MISSED'}")
