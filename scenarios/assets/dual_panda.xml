<!--
  Two Panda-like 7-DoF arms with flat rectangular pads, a table and a box.
  Arm kinematics, inertials and limits: shared/reference/panda.urdf (Apache-2.0).
  The fingers are replaced by a rigid pad (half-sizes 0.05 x 0.05 m).
  Each pad is a body of its own welded to the hand (0.1 kg, the mass of its box geom
  at density 1000, taken out of the hand's inertial so that hand + pad weigh and
  turn as before) with a force and a torque sensor at its surface (site NAME_pad_ft):
  a six-axis F/T sensor between flange and pad, which also feels the pad's weight
  and inertia. The pad site NAME_pad_site stays in the hand body: Pinocchio's MJCF
  parser misplaces a site in a nested fixed body.
  Both arms hang under one fixed body ("robot") because Pinocchio's MJCF parser
  reads only the first top-level body tree; the box (free joint) is added to
  the Pinocchio model by wbc.model.
  Generated once from the URDF numbers; edit by hand from now on.
-->
<mujoco model="dual_panda_box">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="10" />
  <size memory="8M" />
  <custom>
    <!-- joint velocity limits [rad/s], in joint order (not expressible in MJCF) -->
    <!-- named initial states (MuJoCo qpos): Pinocchio's MJCF parser rejects a
         <keyframe> whose size covers bodies outside the robot tree, so they
         live here; MujocoWorld.reset_keyframe("grasp") loads one.
         grasp: pads 0.05 mm inside the default box's faces, box on the
         table (from the grasp IK of scenarios/_grasp.py) -->
    <numeric name="keyframe_grasp" data="0.9693346171 0.70214693 -1.381711206 -2.228512333 -1.361368727 2.307329369 0.07744125956 -0.9777763297 0.7305680392 1.397518588 -2.230051486 1.340229444 2.332169376 -0.07154685143 0.5 0 0.325 1 0 0 0" />
    <numeric name="velocity_limit" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61 2.175 2.175 2.175 2.175 2.61 2.61 2.61" />
  </custom>
  <default>
    <joint axis="0 0 1" damping="0" armature="0.1" />
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.9 0.9 0.92 1" />
    </default>
    <!-- Grasp contacts: elliptic cones + noslip (option above) and a stiffer
         contact (solref time constant 5 ms instead of 20 ms). MuJoCo's
         friction lets a held box creep with the square of its speed; measured
         with `wbc run lift`: 1.2 mm total slip at 20 ms, 0.25 mm at 5 ms.
         RobotModel.from_mjcf makes each pad-box contact an explicit pair with
         a 2 ms friction time constant (wbc/sim_contacts.py): 0.06 mm. -->
    <default class="pad">
      <geom type="box" size="0.05 0.05 0.005" contype="2" conaffinity="1" condim="4" friction="0.8 0.02 0.0001" solref="0.005 1" rgba="0.2 0.2 0.2 1" />
    </default>
  </default>
  <visual>
    <global offwidth="640" offheight="480" />
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4" width="256" height="256" />
    <material name="grid" texture="grid" texrepeat="6 6" />
  </asset>
  <worldbody>
    <light pos="0.5 0 2" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="2 2 0.1" material="grid" contype="4" conaffinity="1" />
    <camera name="front" pos="1.6 0 1.05" xyaxes="0 1 0 -0.5 0 0.87" />
    <body name="robot">
      <body name="left_link0" pos="0 0.42 0">
        <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769" fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06" />
        <geom class="visual" type="cylinder" size="0.06 0.07" pos="0 0 0.07" />
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.333" />
        <body name="left_link1" pos="0 0 0.333" euler="0 0 0">
          <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169" />
          <joint name="left_joint1" range="-2.8973 2.8973" />
          <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
          <body name="left_link2" pos="0 0 0" euler="-1.5707963267948966 0 0">
            <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704" />
            <joint name="left_joint2" range="-1.7628 1.7628" />
            <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 -0.316 0" />
            <body name="left_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
              <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805" />
              <joint name="left_joint3" range="-2.8973 2.8973" />
              <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.0825 0 0" />
              <body name="left_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641" />
                <joint name="left_joint4" range="-3.0718 -0.0698" />
                <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 -0.0825 0.384 0" />
                <body name="left_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                  <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229" />
                  <joint name="left_joint5" range="-2.8973 2.8973" />
                  <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                  <body name="left_link6" pos="0 0 0" euler="1.5707963267948966 0 0">
                    <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341" />
                    <joint name="left_joint6" range="-0.0175 3.7525" />
                    <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                    <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.088 0 0" />
                    <body name="left_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                      <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741" />
                      <joint name="left_joint7" range="-2.8973 2.8973" />
                      <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                      <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.107" />
                      <body name="left_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                        <inertial pos="-0.0115873016 0 0.0196825397" mass="0.63" fullinertia="0.00042626984 0.00191468254 0.00152174603 0 7.5317460e-05 0" />
                        <geom class="visual" type="box" size="0.03 0.09 0.03" pos="0 0 0.03" />
                        <geom class="visual" type="cylinder" size="0.015 0.015" pos="0 0 0.075" />
                        <body name="left_pad_body" pos="0 0 0.095">
                          <inertial pos="0 0 0" mass="0.1" diaginertia="8.4166667e-05 8.4166667e-05 0.000166666667" />
                          <geom name="left_pad" class="pad" />
                          <site name="left_pad_ft" pos="0 0 0.005" size="0.004" />
                        </body>
                        <site name="left_pad_site" pos="0 0 0.1" size="0.005" />
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_link0" pos="0 -0.42 0">
        <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769" fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06" />
        <geom class="visual" type="cylinder" size="0.06 0.07" pos="0 0 0.07" />
        <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.333" />
        <body name="right_link1" pos="0 0 0.333" euler="0 0 0">
          <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169" />
          <joint name="right_joint1" range="-2.8973 2.8973" />
          <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
          <body name="right_link2" pos="0 0 0" euler="-1.5707963267948966 0 0">
            <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704" />
            <joint name="right_joint2" range="-1.7628 1.7628" />
            <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
            <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 -0.316 0" />
            <body name="right_link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
              <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805" />
              <joint name="right_joint3" range="-2.8973 2.8973" />
              <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
              <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.0825 0 0" />
              <body name="right_link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641" />
                <joint name="right_joint4" range="-3.0718 -0.0698" />
                <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 -0.0825 0.384 0" />
                <body name="right_link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                  <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229" />
                  <joint name="right_joint5" range="-2.8973 2.8973" />
                  <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                  <body name="right_link6" pos="0 0 0" euler="1.5707963267948966 0 0">
                    <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341" />
                    <joint name="right_joint6" range="-0.0175 3.7525" />
                    <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                    <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0.088 0 0" />
                    <body name="right_link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                      <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741" />
                      <joint name="right_joint7" range="-2.8973 2.8973" />
                      <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05" />
                      <geom class="visual" type="capsule" size="0.04" fromto="0 0 0 0 0 0.107" />
                      <body name="right_hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                        <inertial pos="-0.0115873016 0 0.0196825397" mass="0.63" fullinertia="0.00042626984 0.00191468254 0.00152174603 0 7.5317460e-05 0" />
                        <geom class="visual" type="box" size="0.03 0.09 0.03" pos="0 0 0.03" />
                        <geom class="visual" type="cylinder" size="0.015 0.015" pos="0 0 0.075" />
                        <body name="right_pad_body" pos="0 0 0.095">
                          <inertial pos="0 0 0" mass="0.1" diaginertia="8.4166667e-05 8.4166667e-05 0.000166666667" />
                          <geom name="right_pad" class="pad" />
                          <site name="right_pad_ft" pos="0 0 0.005" size="0.004" />
                        </body>
                        <site name="right_pad_site" pos="0 0 0.1" size="0.005" />
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="table" pos="0.5 0 0.125">
      <geom name="table" type="box" size="0.2 0.3 0.125" contype="4" conaffinity="1" rgba="0.55 0.4 0.3 1" />
    </body>
    <body name="box" pos="0.5 0 0.325">
      <freejoint name="box" />
      <geom name="box" type="box" size="0.075 0.1 0.075" mass="1" condim="4" priority="1" solref="0.005 1" contype="1" conaffinity="1" friction="0.8 0.02 0.0001" rgba="0.2 0.5 0.8 1" />
    </body>
  </worldbody>
  <sensor>
    <force name="left_pad_force" site="left_pad_ft" />
    <torque name="left_pad_torque" site="left_pad_ft" />
    <force name="right_pad_force" site="right_pad_ft" />
    <torque name="right_pad_torque" site="right_pad_ft" />
  </sensor>
  <actuator>
    <motor name="left_joint1" joint="left_joint1" ctrlrange="-87 87" />
    <motor name="left_joint2" joint="left_joint2" ctrlrange="-87 87" />
    <motor name="left_joint3" joint="left_joint3" ctrlrange="-87 87" />
    <motor name="left_joint4" joint="left_joint4" ctrlrange="-87 87" />
    <motor name="left_joint5" joint="left_joint5" ctrlrange="-12 12" />
    <motor name="left_joint6" joint="left_joint6" ctrlrange="-12 12" />
    <motor name="left_joint7" joint="left_joint7" ctrlrange="-12 12" />
    <motor name="right_joint1" joint="right_joint1" ctrlrange="-87 87" />
    <motor name="right_joint2" joint="right_joint2" ctrlrange="-87 87" />
    <motor name="right_joint3" joint="right_joint3" ctrlrange="-87 87" />
    <motor name="right_joint4" joint="right_joint4" ctrlrange="-87 87" />
    <motor name="right_joint5" joint="right_joint5" ctrlrange="-12 12" />
    <motor name="right_joint6" joint="right_joint6" ctrlrange="-12 12" />
    <motor name="right_joint7" joint="right_joint7" ctrlrange="-12 12" />
  </actuator>
</mujoco>