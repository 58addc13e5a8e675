<!--
  A 1-DoF slider for the interaction example of seed 000 ("a stable controller
  in isolation may not be stable in interaction"): a cart of mass m = 1 kg on a
  horizontal slide joint with viscous friction b = 4 N·s/m (MuJoCo joint
  damping, integrated implicitly; Pinocchio ignores it, so controllers of this
  model must not rely on State.h for it) and a motor (gear 1). No gravity
  acts along the slide. Used by tests/test_baselines_force.py with
  wbc.baselines.interaction_1dof; slider_2mass.xml couples a second mass.
  Load with RobotModel.from_mjcf(path, pads=(), object_body=None).
-->
<mujoco model="slider_1dof">
  <compiler autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <worldbody>
    <body name="robot">
      <body name="cart">
        <inertial pos="0 0 0" mass="1" diaginertia="0.0017 0.0017 0.0017"/>
        <joint name="x" type="slide" axis="1 0 0" damping="4" armature="0"/>
        <geom name="cart" type="box" size="0.05 0.05 0.05" contype="0" conaffinity="0"
              rgba="0.2 0.5 0.8 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="x" joint="x" ctrlrange="-1000 1000"/>
  </actuator>
</mujoco>
