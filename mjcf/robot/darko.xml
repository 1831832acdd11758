<!--
  DARKO mobile manipulator: RB-Kairos-sized holonomic base + Franka Panda + parallel gripper,
  a wrist camera (RealSense D435i), a fixed front camera and a rear camera on a pan joint
  (Azure Kinect), and two 2D lidar origins (SICK microScan).

  Frames: the base frame has x forward, z up, origin on the floor under the base centre.
  The Panda chain follows the published modified-DH table (Craig): each link body sits at
  (a, -d sin(alpha), d cos(alpha)) rotated by alpha about x, with its joint on the body z axis.
  Geometry is primitive (capsules, boxes, cylinders); every link carries collision geoms.
  Included by the scenes in ../scenes.
-->
<mujoco model="darko">
  <!-- the same as the scenes' compiler settings, so that this file also loads on its own -->
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="darko">
      <geom contype="1" conaffinity="1" condim="3" friction="1 0.005 0.0001" solref="0.01 1"/>
      <joint damping="0" armature="0"/>
      <default class="arm">
        <!-- no passive damping: it would cap each joint at force limit / damping, far below the
             Panda's velocity limits. The servos below carry the damping (kv), relative to the
             commanded velocity's integral, so a saturated command reaches the velocity limit. -->
        <joint damping="0" armature="0.1"/>
        <geom type="capsule" material="panda_white"/>
        <default class="arm_dark">
          <geom material="panda_dark"/>
        </default>
      </default>
      <default class="finger">
        <geom type="box" material="panda_dark" friction="1.5 0.01 0.001" solref="0.004 1" solimp="0.95 0.99 0.001" condim="4"/>
        <joint type="slide" range="0 0.04" damping="5" armature="0.05"/>
      </default>
      <default class="wheel">
        <geom type="cylinder" size="0.127 0.05" material="rubber" zaxis="0 1 0"/>
      </default>
      <default class="decor">
        <geom contype="0" conaffinity="0" group="1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="panda_white" rgba="0.93 0.93 0.93 1"/>
    <material name="panda_dark" rgba="0.2 0.2 0.22 1"/>
    <material name="kairos_body" rgba="0.85 0.45 0.1 1"/>
    <material name="kairos_deck" rgba="0.25 0.25 0.27 1"/>
    <material name="rubber" rgba="0.08 0.08 0.08 1"/>
    <material name="sensor_black" rgba="0.05 0.05 0.06 1"/>
    <material name="lidar_yellow" rgba="0.95 0.8 0.1 1"/>
    <material name="ee_marker" rgba="1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="darko">
      <!-- Holonomic base: world-frame slides then yaw; the env maps base-frame twists onto them. -->
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.25" mass="105" diaginertia="6.0 7.5 9.5"/>
      <site name="base_center" pos="0 0 0.3" size="0.02" rgba="0 0 1 0.3" group="4"/>
      <!-- RB-Kairos footprint about 0.76 x 0.67 m -->
      <geom name="chassis" type="box" size="0.38 0.335 0.16" pos="0 0 0.30" material="kairos_body"/>
      <geom name="deck" type="box" size="0.36 0.315 0.01" pos="0 0 0.47" material="kairos_deck"/>
      <!-- mecanum wheels: radius 0.127 m, half wheel base 0.21528 m, half track 0.259 m; kept 2 mm off the floor -->
      <geom name="wheel_fl" class="wheel" pos="0.21528 0.259 0.129"/>
      <geom name="wheel_fr" class="wheel" pos="0.21528 -0.259 0.129"/>
      <geom name="wheel_rl" class="wheel" pos="-0.21528 0.259 0.129"/>
      <geom name="wheel_rr" class="wheel" pos="-0.21528 -0.259 0.129"/>
      <!-- two 2D lidars on opposite corners; the env casts their fans in the site's xy plane -->
      <geom name="lidar_front_body" type="cylinder" size="0.04 0.04" pos="0.37 0.325 0.2" material="lidar_yellow"/>
      <geom name="lidar_rear_body" type="cylinder" size="0.04 0.04" pos="-0.37 -0.325 0.2" material="lidar_yellow"/>
      <site name="lidar_front" pos="0.42 0.375 0.2" euler="0 0 45" size="0.01" group="4"/>
      <site name="lidar_rear" pos="-0.42 -0.375 0.2" euler="0 0 -135" size="0.01" group="4"/>
      <!-- front camera (Azure Kinect, 59 deg vertical field of view), looking forward and 20 deg down -->
      <geom name="front_cam_body" type="box" size="0.02 0.05 0.02" pos="0.39 0 0.40" material="sensor_black"/>
      <camera name="front" pos="0.41 0 0.40" xyaxes="0 -1 0 0.342 0 0.940" fovy="59"/>
      <!-- mast for the rear camera -->
      <geom name="mast" type="cylinder" size="0.025 0.50" pos="-0.30 0.22 0.96" material="kairos_deck"/>
      <body name="cam_mount" pos="-0.30 0.22 1.48">
        <joint name="cam_pan" type="hinge" axis="0 0 1" range="-2.0 2.0" damping="2" armature="0.01"/>
        <inertial pos="0 0 0" mass="0.6" diaginertia="0.002 0.002 0.002"/>
        <geom name="rear_cam_body" type="box" size="0.05 0.06 0.025" pos="0.02 0 0" material="sensor_black"/>
        <!-- rear camera (Azure Kinect), looking forward past the arm and 40 deg down -->
        <camera name="rear" pos="0.075 0 0" xyaxes="0 -1 0 0.643 0 0.766" fovy="59"/>
      </body>

      <!-- Franka Panda mounted on the front half of the deck -->
      <body name="link0" pos="0.20 0 0.48" childclass="arm">
        <inertial pos="-0.04 0 0.06" mass="0.63" diaginertia="0.003 0.003 0.003"/>
        <geom name="link0_c" type="cylinder" size="0.07 0.07" pos="0 0 0.07" class="arm_dark"/>
        <body name="link1" pos="0 0 0.333" gravcomp="1">
          <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
          <geom name="link1_c" fromto="0 0 -0.19 0 0 -0.06" size="0.06" mass="4.971"/>
          <geom name="link1_hub" type="cylinder" size="0.06 0.065" quat="1 1 0 0" mass="0"/>
          <body name="link2" quat="1 -1 0 0" gravcomp="1">
            <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
            <geom name="link2_c" fromto="0 0 0 0 -0.20 0" size="0.06" mass="0.647"/>
            <geom name="link2_hub" type="cylinder" size="0.06 0.065" mass="0"/>
            <body name="link3" pos="0 -0.316 0" quat="1 1 0 0" gravcomp="1">
              <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
              <geom name="link3_c" fromto="0 0 -0.15 0 0 -0.04" size="0.06" mass="3.229"/>
              <geom name="link3_elbow" fromto="0 0 0 0.0825 0 0" size="0.055" mass="0"/>
              <body name="link4" pos="0.0825 0 0" quat="1 1 0 0" gravcomp="1">
                <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
                <geom name="link4_hub" type="cylinder" size="0.06 0.06" mass="3.588"/>
                <geom name="link4_c" fromto="0 0 0 -0.0825 0.1 0" size="0.055" mass="0"/>
                <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0" gravcomp="1">
                  <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                  <geom name="link5_c" fromto="0 0 -0.26 0 0 -0.08" size="0.05" mass="1.226"/>
                  <geom name="link5_wrist" fromto="0 0.08 -0.06 0 0.08 0" size="0.04" mass="0"/>
                  <body name="link6" quat="1 1 0 0" gravcomp="1">
                    <joint name="joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                    <geom name="link6_c" fromto="0 0 -0.03 0.088 0 -0.03" size="0.045" mass="1.667"/>
                    <body name="link7" pos="0.088 0 0" quat="1 1 0 0" gravcomp="1">
                      <joint name="joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                      <geom name="link7_c" type="cylinder" size="0.045 0.04" pos="0 0 0.03" mass="0.736" class="arm_dark"/>
                      <!-- hand: 0.107 m beyond link 7 (the flange), rotated -pi/4 about the flange z axis -->
                      <body name="hand" pos="0 0 0.107" quat="0.9238795325112867 0 0 -0.3826834323650898" gravcomp="1">
                        <geom name="hand_c" type="box" size="0.025 0.095 0.03" pos="0 0 0.03" mass="0.73"/>
                        <geom name="hand_mount" type="cylinder" size="0.04 0.005" pos="0 0 0.005" mass="0" class="arm_dark"/>
                        <!-- wrist camera (RealSense D435i, 42 deg vertical field of view), looking past the fingers -->
                        <geom name="wrist_cam_body" type="box" size="0.012 0.045 0.013" pos="0.058 0 0.03" mass="0" material="sensor_black"/>
                        <camera name="wrist" pos="0.07 0 0.03" xyaxes="0 -1 0 -0.966 0 -0.259" fovy="42"/>
                        <site name="ee" pos="0 0 0.1034" size="0.008" material="ee_marker" group="4"/>
                        <body name="finger_left" pos="0 0 0.0584" gravcomp="1">
                          <joint name="finger_left" class="finger" axis="0 1 0"/>
                          <geom name="finger_left_pad" class="finger" size="0.01 0.008 0.0225" pos="0 0.008 0.0225" mass="0.015"/>
                        </body>
                        <body name="finger_right" pos="0 0 0.0584" gravcomp="1">
                          <joint name="finger_right" class="finger" axis="0 -1 0"/>
                          <geom name="finger_right_pad" class="finger" size="0.01 0.008 0.0225" pos="0 -0.008 0.0225" mass="0.015"/>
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
    </body>
  </worldbody>

  <contact>
    <exclude body1="base" body2="link1"/>
    <exclude body1="hand" body2="finger_left"/>
    <exclude body1="hand" body2="finger_right"/>
    <exclude body1="finger_left" body2="finger_right"/>
    <exclude body1="link7" body2="hand"/>
    <exclude body1="link5" body2="link7"/>
  </contact>

  <tendon>
    <fixed name="gripper_split">
      <joint joint="finger_left" coef="0.5"/>
      <joint joint="finger_right" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="finger_left" joint2="finger_right" solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- base: world-frame velocity servos, commands limited in the base frame by the env -->
    <velocity name="base_x" joint="base_x" kv="4000" ctrlrange="-1 1" forcerange="-2000 2000"/>
    <velocity name="base_y" joint="base_y" kv="4000" ctrlrange="-1 1" forcerange="-2000 2000"/>
    <velocity name="base_yaw" joint="base_yaw" kv="800" ctrlrange="-1.5 1.5" forcerange="-1000 1000"/>
    <!-- arm: integrated-velocity servos (ctrl = joint velocity, activation = position target,
         force = kp (target - q) - kv qdot within the Panda's torque limits). kv / kp = 0.03 s is
         the time constant with which a velocity step is tracked (about 35 ms to 63 %, under 2 %
         overshoot); at a steady velocity v the target leads the joint by v kv / kp. -->
    <intvelocity name="joint1" joint="joint1" kp="4500" kv="135" ctrlrange="-2.175 2.175" actrange="-2.8973 2.8973" forcerange="-87 87"/>
    <intvelocity name="joint2" joint="joint2" kp="4500" kv="135" ctrlrange="-2.175 2.175" actrange="-1.7628 1.7628" forcerange="-87 87"/>
    <intvelocity name="joint3" joint="joint3" kp="3500" kv="105" ctrlrange="-2.175 2.175" actrange="-2.8973 2.8973" forcerange="-87 87"/>
    <intvelocity name="joint4" joint="joint4" kp="3500" kv="105" ctrlrange="-2.175 2.175" actrange="-3.0718 -0.0698" forcerange="-87 87"/>
    <intvelocity name="joint5" joint="joint5" kp="2000" kv="60" ctrlrange="-2.61 2.61" actrange="-2.8973 2.8973" forcerange="-12 12"/>
    <intvelocity name="joint6" joint="joint6" kp="2000" kv="60" ctrlrange="-2.61 2.61" actrange="-0.0175 3.7525" forcerange="-12 12"/>
    <intvelocity name="joint7" joint="joint7" kp="2000" kv="60" ctrlrange="-2.61 2.61" actrange="-2.8973 2.8973" forcerange="-12 12"/>
    <!-- gripper: one position servo on the mean finger opening (0 closed, 0.04 open per finger) -->
    <position name="gripper" tendon="gripper_split" kp="2000" kv="40" ctrlrange="0 0.04" forcerange="-100 100"/>
    <!-- rear camera pan (phi_cam) -->
    <intvelocity name="cam_pan" joint="cam_pan" kp="40" ctrlrange="-1.5 1.5" actrange="-2.0 2.0" forcerange="-10 10"/>
  </actuator>
</mujoco>
