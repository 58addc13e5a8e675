"""Quickstart: the task-stack API on the dual-arm box scene (the README's example)."""

import numpy as np
import pinocchio as pin

from wbc import MujocoWorld, ObjectEstimator, QPController, RobotModel, State, assets, simulate
from wbc.constraints import ContactWrenchCone, EnergyTank, NormalForceLimits, TorqueLimits
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization

robot = RobotModel.from_mjcf(assets.path("dual_panda.xml"))  # two arms, pads, a 1 kg box
world = MujocoWorld(robot)
world.reset_keyframe("grasp")  # pads touching the box as it rests on the table
state = State(robot)
estimator = ObjectEstimator(robot, world.object_pose())  # the box as perception sees it
state.update(*estimator.estimate(world.read()))  # measured joints, estimated box
state.set_grasp()  # each pad holds the box where it touches it now

impedance = ObjectImpedance(1000.0, 30.0, damping_ratio=1.0)  # N/m, N·m/rad
controller = QPController(
    robot,
    [impedance, InternalForce(30.0), Posture(25.0, null_space_of=[impedance]), Regularization()],
    [ContactWrenchCone(0.8), NormalForceLimits(1.0), TorqueLimits(), EnergyTank([impedance])],
    solver="proxsuite",
)
start = state.T_world_object.copy()
impedance.set_target(start * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))  # 5 cm up
log = simulate(world, state, controller, duration=2.0)
print(f"box rose {world.object_pose().translation[2] - start.translation[2]:.4f} m")
