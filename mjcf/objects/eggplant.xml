<!-- Eggplant (unseen object): 0.20 m long, 64 mm thick, 0.25 kg, with a green calyx. -->
<mujoco model="eggplant">
  <asset>
    <material name="eggplant_skin" rgba="0.28 0.08 0.3 1" specular="0.6" shininess="0.6"/>
    <material name="eggplant_calyx" rgba="0.2 0.5 0.15 1"/>
  </asset>
  <worldbody>
    <body name="eggplant" pos="1.0 -40 0.04">
      <freejoint name="eggplant"/>
      <geom name="eggplant_body" type="ellipsoid" size="0.085 0.032 0.032" mass="0.24" material="eggplant_skin" friction="1.2 0.01 0.001" condim="4"/>
      <geom name="eggplant_calyx" type="cylinder" fromto="0.075 0 0 0.105 0 0" size="0.012" mass="0.01" material="eggplant_calyx" friction="1.2 0.01 0.001" condim="4"/>
    </body>
  </worldbody>
</mujoco>
