"""A newcomer's task in NumPy, added to the quickstart stack: damping of the box's spin.

    python examples/custom_task.py

``SpinDamping`` asks the box for ``ω̇ = −d ω`` (world frame) as the least-squares
term ``½ w ‖J_ω q̈ + J̇_ω v + d ω‖²``; it uses only the public API and costs
only its own few NumPy calls per tick.
"""

import numpy as np
import pinocchio as pin

from wbc import (
    MujocoWorld,
    ObjectEstimator,
    Objective,
    QPController,
    RobotModel,
    State,
    Task,
    assets,
    simulate,
)
from wbc.constraints import ContactWrenchCone, EnergyTank, NormalForceLimits, TorqueLimits
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization


class SpinDamping(Task):
    """Damp the box's angular velocity with ``damping`` [1/s]."""

    name = "spin_damping"

    def __init__(self, damping: float = 5.0, *, weight: float = 0.1) -> None:
        super().__init__(weight=weight)
        self.damping = damping  # [1/s], a plain attribute: change it any tick

    def compute(self, ctx):  # noqa: ANN001, ANN201 - the Task contract: an Objective
        state, layout = ctx.state, ctx.layout
        A = np.zeros((3, layout.n))
        A[:, layout.qdd] = state.J_object[3:]  # ω̇ = J_ω q̈ + J̇_ω v
        b = -self.damping * state.v_object[3:] - state.a_object_drift[3:]
        return Objective(A, b, self.weight)


robot = RobotModel.from_mjcf(assets.path("dual_panda.xml"))
world = MujocoWorld(robot)
world.reset_keyframe("grasp")
state = State(robot)
state.update(*ObjectEstimator(robot, world.object_pose()).estimate(world.read()))
state.set_grasp()

impedance = ObjectImpedance(1000.0, 30.0, damping_ratio=1.0)
spin = SpinDamping(5.0)
controller = QPController(
    robot,
    [impedance, spin, InternalForce(30.0), Posture(25.0, null_space_of=[impedance]),
     Regularization()],
    [ContactWrenchCone(0.8), NormalForceLimits(1.0), TorqueLimits(), EnergyTank([impedance])],
)  # fmt: skip
start = state.T_world_object.copy()
impedance.set_target(start * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))  # 5 cm up
log = simulate(world, state, controller, duration=2.0)
print(f"box rose {world.object_pose().translation[2] - start.translation[2]:.4f} m")
print(f"fallback cycles {int(log['fallback'].sum())}")
