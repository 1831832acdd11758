<!-- Eggplant (unseen object): 0.20 m long, 64 mm thick, 0.25 kg, with a green calyx. Its body
     is an ellipsoid of revolution, which rolls along its side without end on a contact that
     resists sliding alone (5 cm in six seconds, once set down); a real eggplant's uneven, soft
     skin does not, so its contacts resist rolling too (condim 6, rolling friction 0.01 m: at
     0.001 and 0.003 it still crept 6.6 and 2.2 mm in six seconds, at 0.01 0.3 mm). -->
<mujoco model="eggplant">
  <asset>
    <material name="eggplant_skin" rgba="0.28 0.08 0.3 1" specular="0.6" shininess="0.6"/>
    <material name="eggplant_calyx" rgba="0.2 0.5 0.15 1"/>
  </asset>
  <worldbody>
    <body name="eggplant" pos="1.0 -40 0.04">
      <freejoint name="eggplant"/>
      <geom name="eggplant_body" type="ellipsoid" size="0.085 0.032 0.032" mass="0.24" material="eggplant_skin" friction="1.2 0.01 0.01" condim="6"/>
      <geom name="eggplant_calyx" type="cylinder" fromto="0.075 0 0 0.105 0 0" size="0.012" mass="0.01" material="eggplant_calyx" friction="1.2 0.01 0.001" condim="4"/>
    </body>
  </worldbody>
</mujoco>
