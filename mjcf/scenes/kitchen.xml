<!--
  Kitchen scene: a counter with base cabinets and wall cabinets along the back wall (y = 3.3 m),
  a stove on the counter with a pot, a microwave whose door swings on a hinge joint (`door`)
  and has a handle, a dining table, and mocap obstacles that tasks place per episode. The
  `target_mark` mocap is the marked delivery place of pick-and-place.
-->
<mujoco model="kitchen">
  <include file="common.xml"/>
  <asset>
    <material name="wall" rgba="0.86 0.84 0.8 1"/>
    <material name="cabinet" rgba="0.78 0.74 0.66 1"/>
    <material name="countertop" rgba="0.3 0.3 0.32 1"/>
    <material name="stove_black" rgba="0.08 0.08 0.09 1"/>
    <material name="burner" rgba="0.3 0.1 0.08 1"/>
    <material name="microwave_shell" rgba="0.85 0.85 0.87 1"/>
    <material name="microwave_glass" rgba="0.1 0.12 0.14 0.85"/>
  </asset>
  <worldbody>
    <!-- third-person view for videos (not an observation): the kitchen from behind the start -->
    <camera name="agentview" pos="-0.9 -1.6 3.2" xyaxes="0.811 -0.585 0 0.304 0.421 0.854" fovy="50"/>
    <geom name="back_wall" type="box" size="3.0 0.05 1.3" pos="1.5 3.35 1.3" material="wall"/>
    <!-- counter: 0.9 m high, 0.6 m deep, from x = -0.2 to 3.2 -->
    <body name="counter" pos="1.5 3.0 0">
      <geom name="counter_cabinet" type="box" size="1.7 0.28 0.43" pos="0 0.02 0.43" material="cabinet"/>
      <geom name="counter_top" type="box" size="1.7 0.3 0.02" pos="0 0 0.88" material="countertop"/>
      <geom name="wall_cabinet" type="box" size="1.7 0.18 0.35" pos="0 0.12 1.85" material="cabinet"/>
      <site name="counter_surface" pos="0 0 0.9" size="1.7 0.3 0.001" type="box" rgba="0 0 0 0" group="4"/>
    </body>
    <!-- stove on the counter, with a pot as the container -->
    <body name="stove" pos="0.6 2.95 0.9">
      <geom name="stove_top" type="box" size="0.3 0.25 0.01" pos="0 0 0.01" material="stove_black"/>
      <site name="stove_surface" pos="0 0 0.02" size="0.3 0.25 0.001" type="box" rgba="0 0 0 0" group="4"/>
      <geom name="burner_0" type="cylinder" size="0.08 0.002" pos="-0.15 -0.1 0.021" material="burner" contype="0" conaffinity="0"/>
      <geom name="burner_1" type="cylinder" size="0.08 0.002" pos="0.15 -0.1 0.021" material="burner" contype="0" conaffinity="0"/>
      <geom name="burner_2" type="cylinder" size="0.06 0.002" pos="-0.15 0.12 0.021" material="burner" contype="0" conaffinity="0"/>
      <geom name="burner_3" type="cylinder" size="0.06 0.002" pos="0.15 0.12 0.021" material="burner" contype="0" conaffinity="0"/>
    </body>
    <body name="pot" mocap="true" pos="0.45 2.85 0.92">
      <geom name="pot_floor" type="cylinder" size="0.16 0.005" pos="0 0 0.005" material="metal"/>
      <geom name="pot_wall_0" type="box" size="0.005 0.067 0.04" pos="0.1550 0.0000 0.045" material="metal"/>
      <geom name="pot_wall_1" type="box" size="0.005 0.067 0.04" pos="0.1096 0.1096 0.045" euler="0 0 0.7854" material="metal"/>
      <geom name="pot_wall_2" type="box" size="0.005 0.067 0.04" pos="0.0000 0.1550 0.045" euler="0 0 1.5708" material="metal"/>
      <geom name="pot_wall_3" type="box" size="0.005 0.067 0.04" pos="-0.1096 0.1096 0.045" euler="0 0 2.3562" material="metal"/>
      <geom name="pot_wall_4" type="box" size="0.005 0.067 0.04" pos="-0.1550 0.0000 0.045" material="metal"/>
      <geom name="pot_wall_5" type="box" size="0.005 0.067 0.04" pos="-0.1096 -0.1096 0.045" euler="0 0 3.9270" material="metal"/>
      <geom name="pot_wall_6" type="box" size="0.005 0.067 0.04" pos="-0.0000 -0.1550 0.045" euler="0 0 4.7124" material="metal"/>
      <geom name="pot_wall_7" type="box" size="0.005 0.067 0.04" pos="0.1096 -0.1096 0.045" euler="0 0 5.4978" material="metal"/>
      <site name="pot_inside" type="cylinder" size="0.15 0.045" pos="0 0 0.05" rgba="0 0 0 0" group="4"/>
    </body>
    <!-- microwave on the counter; its door hinges on the left front edge and opens towards -x -->
    <body name="microwave" pos="2.2 2.98 0.9">
      <geom name="microwave_bottom" type="box" size="0.25 0.19 0.01" pos="0 0 0.01" material="microwave_shell"/>
      <geom name="microwave_top" type="box" size="0.25 0.19 0.01" pos="0 0 0.29" material="microwave_shell"/>
      <geom name="microwave_left" type="box" size="0.01 0.19 0.14" pos="-0.24 0 0.15" material="microwave_shell"/>
      <geom name="microwave_right" type="box" size="0.01 0.19 0.14" pos="0.24 0 0.15" material="microwave_shell"/>
      <geom name="microwave_back" type="box" size="0.23 0.01 0.14" pos="0 0.18 0.15" material="microwave_shell"/>
      <body name="microwave_door" pos="-0.25 -0.2 0.15">
        <joint name="door" type="hinge" axis="0 0 1" range="-1.9 0" damping="0.3" frictionloss="0.05" armature="0.01"/>
        <geom name="door_panel" type="box" size="0.25 0.01 0.15" pos="0.25 0 0" mass="0.8" material="microwave_shell"/>
        <geom name="door_window" type="box" size="0.16 0.002 0.1" pos="0.21 -0.011 0" material="microwave_glass" contype="0" conaffinity="0"/>
        <geom name="handle" type="capsule" fromto="0.45 -0.05 -0.08 0.45 -0.05 0.08" size="0.012" mass="0.05" material="metal"/>
        <geom name="handle_post_top" type="box" size="0.008 0.02 0.008" pos="0.45 -0.03 0.075" mass="0.01" material="metal"/>
        <geom name="handle_post_bottom" type="box" size="0.008 0.02 0.008" pos="0.45 -0.03 -0.075" mass="0.01" material="metal"/>
        <site name="handle_grasp" pos="0.45 -0.05 0" size="0.01" rgba="0 1 0 0.5" group="4"/>
      </body>
    </body>
    <!-- dining table -->
    <body name="table" pos="3.0 0.2 0">
      <geom name="table_top" type="box" size="0.45 0.45 0.02" pos="0 0 0.73" material="wood"/>
      <geom name="table_leg0" type="cylinder" size="0.025 0.355" pos="0.4 0.4 0.355" material="wood_dark"/>
      <geom name="table_leg1" type="cylinder" size="0.025 0.355" pos="-0.4 0.4 0.355" material="wood_dark"/>
      <geom name="table_leg2" type="cylinder" size="0.025 0.355" pos="0.4 -0.4 0.355" material="wood_dark"/>
      <geom name="table_leg3" type="cylinder" size="0.025 0.355" pos="-0.4 -0.4 0.355" material="wood_dark"/>
      <site name="table_surface" pos="0 0 0.75" size="0.45 0.45 0.001" type="box" rgba="0 0 0 0" group="4"/>
    </body>
    <body name="target_mark" mocap="true" pos="1.3 2.85 0.9">
      <geom name="target_mark" type="cylinder" size="0.09 0.001" pos="0 0 0.001" material="marker_green" contype="0" conaffinity="0"/>
      <site name="target_zone" type="cylinder" size="0.09 0.05" pos="0 0 0.05" rgba="0 0 0 0" group="4"/>
    </body>
    <body name="obstacle_0" mocap="true" pos="-20 -20 0">
      <geom name="obstacle_0" type="box" size="0.25 0.25 0.4" pos="0 0 0.4" material="obstacle_red"/>
    </body>
    <body name="obstacle_1" mocap="true" pos="-21 -20 0">
      <geom name="obstacle_1" type="cylinder" size="0.2 0.45" pos="0 0 0.45" material="obstacle_grey"/>
    </body>
    <body name="obstacle_2" mocap="true" pos="-22 -20 0">
      <geom name="obstacle_2" type="box" size="0.35 0.15 0.5" pos="0 0 0.5" material="obstacle_red"/>
    </body>
  </worldbody>
</mujoco>
