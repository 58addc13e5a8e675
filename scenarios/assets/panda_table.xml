<!--
  The single Panda-like arm of panda.xml (same kinematics, inertials, limits,
  pad and "home" keyframe) in front of a fixed table whose top (z = 0.485 m)
  is 5 mm below the pad in the "home" pose, where the pad faces down (site
  z = -world z): the contact scene of tests/test_baselines_single_arm.py.
  Load with RobotModel.from_mjcf(path, pads=("hand",), object_body=None).

  Contact: only the explicit <pair> pad/table collides (the table geoms have
  contype = conaffinity = 0), so its parameters are the contact's, with no
  mixing with the pad class. solref is in the direct form "-k -b" with a
  constant impedance d = 0.1 (solimp dmin = dmax), so the static force is
  linear in the penetration r. Measured with MuJoCo 4.0.1 (press with a known
  force, at d = 0.95 and d = 0.1): the direct k is a reference acceleration
  scaled by 1/dmax^2, and at rest each contact point carries
  f = k r / ((1 - d) A), A = body_invweight0 of the hand (translational,
  0.1136 1/kg, fixed at compile time). The pad lying flat makes 4 corner
  contacts, so k_e = 4 * 128 / (0.9 * 0.1136) = 5.0e3 N/m (measured
  4.95e3 to 4.98e3 N/m for 10 to 20 N). The small d makes the contact a
  spring-damper in force (R = (1 - d)/d A >> A) whose dynamics are those of
  k_e against the arm's inertia; with d close to 1 the same k_e needs k ~ 7
  1/s^2, a reference so slow that the pad pushed down with 10 N sinks through
  the table.
-->
<mujoco model="panda_table">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="10"/>
  <size memory="8M"/>
  <custom>
    <!-- joint velocity limits [rad/s], in joint order (not expressible in MJCF) -->
    <numeric name="velocity_limit" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61"/>
    <!-- named initial state (MuJoCo qpos) for MujocoWorld.reset_keyframe("home"):
         the Panda "ready" pose, pad about 0.5 m in front of the base -->
    <numeric name="keyframe_home" data="0 -0.785398 0 -2.356194 0 1.570796 0.785398"/>
  </custom>
  <default>
    <joint axis="0 0 1" damping="0" armature="0.1"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.9 0.9 0.92 1"/>
    </default>
    <default class="pad">
      <geom type="box" size="0.05 0.05 0.005" contype="2" conaffinity="1" condim="4"
            friction="0.8 0.02 0.0001" solref="0.005 1" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="6 6"/>
  </asset>
  <worldbody>
    <light pos="0.5 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.1" material="grid" contype="4" conaffinity="1"/>
    <camera name="front" pos="1.9 0 0.9" xyaxes="0 1 0 -0.35 0 0.94"/>
    <body name="robot">
        <body name="link0" pos="0 0 0">
          <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769" fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
          <geom class="visual" type="cylinder" size="0.06 0.07" pos="0 0 0.07"/>
          <body name="link1" pos="0 0 0.333" euler="0 0 0">
            <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
            <joint name="joint1" range="-2.8973 2.8973"/>
            <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
            <body name="link2" pos="0 0 0" euler="-1.5707963267948966 0 0">
              <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
              <joint name="joint2" range="-1.7628 1.7628"/>
              <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
              <body name="link3" pos="0 -0.316 0" euler="1.5707963267948966 0 0">
                <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
                <joint name="joint3" range="-2.8973 2.8973"/>
                <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
                <body name="link4" pos="0.0825 0 0" euler="1.5707963267948966 0 0">
                  <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
                  <joint name="joint4" range="-3.0718 -0.0698"/>
                  <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
                  <body name="link5" pos="-0.0825 0.384 0" euler="-1.5707963267948966 0 0">
                    <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                    <joint name="joint5" range="-2.8973 2.8973"/>
                    <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
                    <body name="link6" pos="0 0 0" euler="1.5707963267948966 0 0">
                      <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                      <joint name="joint6" range="-0.0175 3.7525"/>
                      <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
                      <body name="link7" pos="0.088 0 0" euler="1.5707963267948966 0 0">
                        <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                        <joint name="joint7" range="-2.8973 2.8973"/>
                        <geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/>
                        <body name="hand" pos="0 0 0.107" euler="0 0 -0.7853981633974483">
                          <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                          <geom class="visual" type="box" size="0.03 0.09 0.03" pos="0 0 0.03"/>
                          <geom class="visual" type="cylinder" size="0.015 0.015" pos="0 0 0.075"/>
                          <geom name="hand_pad" class="pad" pos="0 0 0.095"/>
                          <site name="hand_pad_site" pos="0 0 0.1" size="0.005"/>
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
    <!-- table: top surface at z = 0.485 -->
    <body name="table" pos="0.40 0 0">
      <geom name="table_top" type="box" size="0.2 0.25 0.01" pos="0 0 0.475"
            contype="0" conaffinity="0" rgba="0.55 0.4 0.3 1"/>
      <geom name="table_leg" class="visual" type="box" size="0.05 0.05 0.2325" pos="0 0 0.2325"
            rgba="0.45 0.32 0.25 1"/>
    </body>
  </worldbody>
  <contact>
    <!-- the pad's only contact: k_e measured in tests/test_baselines_single_arm.py -->
    <pair name="pad_table" geom1="hand_pad" geom2="table_top" condim="3"
          friction="0.8 0.8 0.005 0.0001 0.0001" solref="-128 -2.5" solimp="0.1 0.1 0.001 0.5 2"/>
  </contact>
  <actuator>
    <motor name="joint1" joint="joint1" ctrlrange="-87 87"/>
    <motor name="joint2" joint="joint2" ctrlrange="-87 87"/>
    <motor name="joint3" joint="joint3" ctrlrange="-87 87"/>
    <motor name="joint4" joint="joint4" ctrlrange="-87 87"/>
    <motor name="joint5" joint="joint5" ctrlrange="-12 12"/>
    <motor name="joint6" joint="joint6" ctrlrange="-12 12"/>
    <motor name="joint7" joint="joint7" ctrlrange="-12 12"/>
  </actuator>
</mujoco>
