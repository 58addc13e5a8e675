"""The controller in a loop of your own, talking to a robot driver, not to a simulator.

A robot driver implements :class:`wbc.World`: ``read()`` the joints (and the
pad F/T sensors where fitted), ``write(tau)``, ``advance()`` to the next
control period. The controller sees only those readings: the box is
estimated from the pads (:class:`wbc.ObjectEstimator`) after one pose from
perception at the start.

``LoopbackDriver`` stands in for the robot: a bare MuJoCo model stepped
behind the driver interface, the way a hardware driver sits behind a
fieldbus. Nothing in the loop below touches it but those three methods.
"""

import mujoco
import numpy as np
import pinocchio as pin

from wbc import Measurement, ObjectEstimator, QPController, RobotModel, State, World, assets
from wbc.constraints import ContactWrenchCone, EnergyTank, NormalForceLimits, TorqueLimits
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization


class LoopbackDriver(World):
    """A "robot" on a raw MuJoCo model: joint encoders in, motor torques out."""

    def __init__(self, robot: RobotModel, keyframe: str, control_dt: float = 1e-3) -> None:
        self.robot, self.control_dt = robot, control_dt
        self._model = robot.mj_model
        self._data = mujoco.MjData(self._model)
        qpos = self._model.numeric(f"keyframe_{keyframe}").data
        self._data.qpos[:] = qpos
        mujoco.mj_forward(self._model, self._data)
        joints = self._model.actuator_trnid[robot.actuator_ids, 0]  # actuator order
        self._qpos = self._model.jnt_qposadr[joints]
        self._dof = self._model.jnt_dofadr[joints]
        self._steps = max(1, round(control_dt / self._model.opt.timestep))

    @property
    def time(self) -> float:
        return float(self._data.time)

    def read(self) -> Measurement:
        d = self._data  # encoders only: no F/T on this driver
        return Measurement(self.time, d.qpos[self._qpos].copy(), d.qvel[self._dof].copy(),
                           np.zeros((0, 6)))  # fmt: skip

    def write(self, tau: np.ndarray) -> None:
        self._data.ctrl[self.robot.actuator_ids] = tau

    def advance(self) -> None:
        mujoco.mj_step(self._model, self._data, nstep=self._steps)

    def box_height(self) -> float:
        """The judge's view of the box (not given to the controller)."""
        return float(self._data.body(self.robot.object_body).xpos[2])


robot = RobotModel.from_mjcf(assets.path("dual_panda.xml"))
driver = LoopbackDriver(robot, "grasp")
start_height = driver.box_height()

# perception, once: the box resting on the table where the scene puts it
box = robot.mj_model.body(robot.object_body)
seen = pin.XYZQUATToSE3(np.r_[box.pos, box.quat[1:], box.quat[:1]])
estimator = ObjectEstimator(robot, seen)
state = State(robot)
state.update(*estimator.estimate(driver.read()))
state.set_grasp()  # the pads hold the box where they touch it now

impedance = ObjectImpedance(1000.0, 30.0, damping_ratio=1.0)
controller = QPController(
    robot,
    [impedance, InternalForce(30.0), Posture(25.0, null_space_of=[impedance]), Regularization()],
    [ContactWrenchCone(0.8), NormalForceLimits(1.0), TorqueLimits(), EnergyTank([impedance])],
)
impedance.set_target(state.T_world_object * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))
controller.reset(state)

for cycle in range(2000):  # 2 s at 1 kHz
    if cycle:  # read the joints, place the box from the pads, book the last step
        measurement = driver.read()
        state.update(*estimator.estimate(measurement, state.grasp), measurement.t)
        controller.after_step(state)
    tau = controller.step(state)  # finite and within the torque limits, always
    if controller.info.fallback:
        print(f"{state.t:.3f} s: fallback ({controller.info.reason})")
    driver.write(tau)
    driver.advance()

print(f"box rose {driver.box_height() - start_height:.4f} m")
