<!--
  The bundled world without an arm: what a URDF arm is simulated in (`rtask run --robot
  arm.urdf`). The same floor, table (top at z = 0), orange, light and external camera as
  scene.xml; the arm's root is attached at (0, 0.4, 0), where the bundled arm's base stands.
-->
<mujoco model="reactive_dsl_world">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.32 0.36 0.42" rgb2="0.26 0.3 0.36"
             width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="table" rgba="0.55 0.56 0.6 1" specular="0.1"/>
    <material name="orange" rgba="1 0.45 0 1" specular="0.3" shininess="0.3"/>
  </asset>

  <custom>
    <text name="designated_object" data="orange"/>
  </custom>

  <worldbody>
    <light name="top" pos="0.4 0.3 2.0" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"
           specular="0.2 0.2 0.2"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor"
          contype="1" conaffinity="7"/>
    <geom name="table" type="box" pos="0.3 0.4 -0.025" size="0.6 0.6 0.025" material="table"
          contype="1" conaffinity="7"/>
    <geom name="table_leg" type="box" pos="0.3 0.4 -0.39" size="0.5 0.5 0.34" rgba="0.3 0.3 0.33 1"
          contype="0" conaffinity="0"/>
    <body name="orange" pos="0.40 0.30 0.04">
      <freejoint name="orange"/>
      <geom name="orange" type="sphere" size="0.04" mass="0.2" material="orange"
            contype="1" conaffinity="7" friction="1.5 0.01 0.001" condim="4"/>
    </body>
    <camera name="external" pos="1.5 -0.6 0.9" xyaxes="0.6207 0.784 0 -0.3065 0.2426 0.9204"
            fovy="50"/>
  </worldbody>
</mujoco>
