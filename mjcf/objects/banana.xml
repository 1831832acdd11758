<!-- Banana (training object): about 0.19 m along its arc, 36 mm thick, 0.12 kg. -->
<mujoco model="banana">
  <asset>
    <material name="banana_yellow" rgba="0.95 0.82 0.2 1"/>
    <material name="banana_tip" rgba="0.35 0.25 0.1 1"/>
  </asset>
  <worldbody>
    <body name="banana" pos="0 -40 0.02">
      <freejoint name="banana"/>
      <geom name="banana_0" type="capsule" fromto="-0.0918 0.0145 0 -0.0481 -0.0071 0" size="0.015" mass="0.025" material="banana_yellow" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="banana_1" type="capsule" fromto="-0.0481 -0.0071 0 0 -0.0145 0" size="0.018" mass="0.035" material="banana_yellow" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="banana_2" type="capsule" fromto="0 -0.0145 0 0.0481 -0.0071 0" size="0.018" mass="0.035" material="banana_yellow" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="banana_3" type="capsule" fromto="0.0481 -0.0071 0 0.0918 0.0145 0" size="0.015" mass="0.025" material="banana_yellow" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="banana_stem" type="cylinder" fromto="0.0918 0.0145 0 0.102 0.022 0" size="0.006" material="banana_tip" contype="0" conaffinity="0" mass="0"/>
    </body>
  </worldbody>
</mujoco>
