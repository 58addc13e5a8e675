<!--
  slider_1dof.xml (cart m = 1 kg, viscous friction b = 4 N·s/m, motor) coupled
  to a second mass m2 = 1 kg that the controller's model does not know: the
  load is its own top-level body on a frictionless slide joint (outside the
  robot tree, so Pinocchio and wbc.State never see it), tied to the cart by a
  joint equality x2 = x (a stiff soft constraint, solref time constant 2 ms).
  The plant the controller drives is then (m + m2) s^2 + b s, as in the seed
  000 example ("interacting with another mass may cause instability").
  Load with RobotModel.from_mjcf(path, pads=(), object_body=None).
-->
<mujoco model="slider_2mass">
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
    <body name="load" pos="0 0.2 0">
      <inertial pos="0 0 0" mass="1" diaginertia="0.0017 0.0017 0.0017"/>
      <joint name="x2" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <geom name="load" type="box" size="0.05 0.05 0.05" contype="0" conaffinity="0"
            rgba="0.8 0.4 0.2 1"/>
    </body>
  </worldbody>
  <equality>
    <joint name="coupling" joint1="x2" joint2="x" polycoef="0 1 0 0 0" solref="0.002 1"/>
  </equality>
  <actuator>
    <motor name="x" joint="x" ctrlrange="-1000 1000"/>
  </actuator>
</mujoco>
