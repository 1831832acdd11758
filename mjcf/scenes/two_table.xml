<!--
  Two-table scene of the whole-body control benchmark: the robot starts near the origin,
  Table A (with the graspable object) stands at x = 3 m, Table B (with the container) at
  y = 3 m. The container and the obstacles are mocap bodies so that tasks can move them per
  episode; obstacles not in use wait off stage.
-->
<mujoco model="two_table">
  <include file="common.xml"/>
  <worldbody>
    <!-- third-person view for videos (not an observation): the whole stage from behind the start -->
    <camera name="agentview" pos="-1.6 -1.9 3.4" xyaxes="0.728 -0.686 0 0.372 0.394 0.841" fovy="50"/>
    <body name="table_a" pos="3.0 0 0">
      <geom name="table_a_top" type="box" size="0.4 0.6 0.02" pos="0 0 0.73" material="wood"/>
      <geom name="table_a_leg0" type="cylinder" size="0.025 0.355" pos="0.35 0.55 0.355" material="wood_dark"/>
      <geom name="table_a_leg1" type="cylinder" size="0.025 0.355" pos="-0.35 0.55 0.355" material="wood_dark"/>
      <geom name="table_a_leg2" type="cylinder" size="0.025 0.355" pos="0.35 -0.55 0.355" material="wood_dark"/>
      <geom name="table_a_leg3" type="cylinder" size="0.025 0.355" pos="-0.35 -0.55 0.355" material="wood_dark"/>
      <site name="table_a_surface" pos="0 0 0.75" size="0.4 0.6 0.001" type="box" rgba="0 0 0 0" group="4"/>
    </body>
    <body name="table_b" pos="0.5 3.0 0">
      <geom name="table_b_top" type="box" size="0.6 0.4 0.02" pos="0 0 0.73" material="wood"/>
      <geom name="table_b_leg0" type="cylinder" size="0.025 0.355" pos="0.55 0.35 0.355" material="wood_dark"/>
      <geom name="table_b_leg1" type="cylinder" size="0.025 0.355" pos="-0.55 0.35 0.355" material="wood_dark"/>
      <geom name="table_b_leg2" type="cylinder" size="0.025 0.355" pos="0.55 -0.35 0.355" material="wood_dark"/>
      <geom name="table_b_leg3" type="cylinder" size="0.025 0.355" pos="-0.55 -0.35 0.355" material="wood_dark"/>
      <site name="table_b_surface" pos="0 0 0.75" size="0.6 0.4 0.001" type="box" rgba="0 0 0 0" group="4"/>
    </body>
    <!-- open container: inner 0.22 x 0.22 x 0.07 m -->
    <body name="container" mocap="true" pos="0.5 2.85 0.75">
      <geom name="container_floor" type="box" size="0.12 0.12 0.005" pos="0 0 0.005" material="container_blue"/>
      <geom name="container_wall_px" type="box" size="0.005 0.12 0.035" pos="0.115 0 0.045" material="container_blue"/>
      <geom name="container_wall_nx" type="box" size="0.005 0.12 0.035" pos="-0.115 0 0.045" material="container_blue"/>
      <geom name="container_wall_py" type="box" size="0.11 0.005 0.035" pos="0 0.115 0.045" material="container_blue"/>
      <geom name="container_wall_ny" type="box" size="0.11 0.005 0.035" pos="0 -0.115 0.045" material="container_blue"/>
      <site name="container_inside" type="box" size="0.11 0.11 0.04" pos="0 0 0.05" rgba="0 0 0 0" group="4"/>
    </body>
    <!-- optional obstacles between the tables, parked off stage unless a task places them -->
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
