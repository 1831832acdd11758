<!--
  Settings shared by every scene: physics options, the fast visual profile (no multisampling,
  no shadows, no reflections, coarser tessellation, one light; the env's `quality` profile turns
  them back on at load time),
  floor, sky and lights, the robot and the three objects (the unused ones wait off stage).
-->
<mujoco model="common">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <statistic center="1.5 1.5 0.6" extent="5"/>
  <visual>
    <global offwidth="1280" offheight="960" azimuth="-130" elevation="-30"/>
    <quality offsamples="0" numslices="12" numstacks="6" shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <map znear="0.01" zfar="60"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.82" rgb2="0.9 0.93 0.96" width="64" height="64"/>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.62 0.6 0.56" rgb2="0.52 0.5 0.47" width="128" height="128" mark="edge" markrgb="0.45 0.43 0.4"/>
    <material name="floor" texture="floor_tex" texrepeat="2 2" texuniform="true" reflectance="0"/>
    <material name="wood" rgba="0.62 0.44 0.26 1"/>
    <material name="wood_dark" rgba="0.42 0.29 0.17 1"/>
    <material name="metal" rgba="0.6 0.62 0.65 1" specular="0.8" shininess="0.8"/>
    <material name="container_blue" rgba="0.15 0.35 0.75 1"/>
    <material name="obstacle_red" rgba="0.75 0.22 0.18 1"/>
    <material name="obstacle_grey" rgba="0.45 0.47 0.5 1"/>
    <material name="marker_green" rgba="0.1 0.75 0.3 0.6"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 6" dir="0.3 0.2 -1" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1" castshadow="false"/>
    <light name="fill" pos="2 2 4" dir="0 0 -1" diffuse="0.25 0.25 0.25" specular="0 0 0" castshadow="false" active="false"/>
    <!-- the third size is the rendering grid spacing: a coarse grid keeps CPU rendering fast -->
    <geom name="floor" type="plane" size="30 30 2" material="floor" condim="3"/>
  </worldbody>

  <include file="../robot/darko.xml"/>
  <include file="../objects/banana.xml"/>
  <include file="../objects/croissant.xml"/>
  <include file="../objects/eggplant.xml"/>
</mujoco>
