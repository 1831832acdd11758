<!-- Croissant (unseen object): about 0.12 m tip to tip, up to 56 mm thick, 0.06 kg. -->
<mujoco model="croissant">
  <asset>
    <material name="croissant_crust" rgba="0.8 0.52 0.2 1"/>
    <material name="croissant_dark" rgba="0.62 0.36 0.12 1"/>
  </asset>
  <worldbody>
    <body name="croissant" pos="0.5 -40 0.02">
      <freejoint name="croissant"/>
      <geom name="croissant_0" type="capsule" fromto="-0.0542 0.0323 0 -0.0476 -0.0048 0" size="0.012" mass="0.006" material="croissant_dark" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="croissant_1" type="capsule" fromto="-0.0476 -0.0048 0 -0.0188 -0.0290 0" size="0.020" mass="0.012" material="croissant_crust" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="croissant_2" type="capsule" fromto="-0.0188 -0.0290 0 0.0188 -0.0290 0" size="0.028" mass="0.024" material="croissant_crust" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="croissant_3" type="capsule" fromto="0.0188 -0.0290 0 0.0476 -0.0048 0" size="0.020" mass="0.012" material="croissant_crust" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="croissant_4" type="capsule" fromto="0.0476 -0.0048 0 0.0542 0.0323 0" size="0.012" mass="0.006" material="croissant_dark" friction="1.2 0.01 0.001" condim="4"/>
    </body>
  </worldbody>
</mujoco>
