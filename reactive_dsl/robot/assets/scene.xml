<!--
  The bundled world for reactive_dsl (what MuJoCo loads): the arm of panda_arm.xml (included, so
  MuJoCo and Pinocchio read the same file), a table whose top is the plane z = 0, and a free
  orange sphere on it.

  Layout (world frame, metres): arm base at (0, 0.4, 0). The plane y = 0.2 is the virtual wall of
  `grasp object keep_visible wall y>=0.2 compliant`: at keyframe `home` the TCP (0.307, 0.4,
  0.487) and the elbow (-0.165, 0.4, 0.615) are 0.2 m beyond it, the orange (centre
  (0.40, 0.30, 0.04), 0.1 m beyond it) is in the eye-in-hand camera's view and within a top-down
  grasp. The translucent wall marker is visual only, in geom group 3, which the controller's
  camera does not render.

  Orange: radius 0.04 m, 0.2 kg, bright orange (rgba 1 0.45 0 1), lit by a directional light
  above the table and the headlight. Cameras: `camera` (eye in hand, 320 x 240, fovy 60 deg,
  defined in panda_arm.xml) and `external` (fixed, for videos).
-->
<mujoco model="reactive_dsl_scene">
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
    <!-- The object `object` stands for in a task (DESIGN: the scene's designated target). -->
    <text name="designated_object" data="orange"/>
  </custom>

  <include file="panda_arm.xml"/>

  <worldbody>
    <light name="top" pos="0.4 0.3 2.0" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"
           specular="0.2 0.2 0.2"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor"
          contype="1" conaffinity="7"/>
    <geom name="table" type="box" pos="0.3 0.4 -0.025" size="0.6 0.6 0.025" material="table"
          contype="1" conaffinity="7"/>
    <geom name="table_leg" type="box" pos="0.3 0.4 -0.39" size="0.5 0.5 0.34" rgba="0.3 0.3 0.33 1"
          contype="0" conaffinity="0"/>
    <geom name="wall_marker" type="box" pos="0.3 0.2 0.3" size="0.6 0.001 0.3"
          rgba="1 0.1 0.1 0.15" contype="0" conaffinity="0" group="3"/>
    <body name="orange" pos="0.40 0.30 0.04">
      <freejoint name="orange"/>
      <geom name="orange" type="sphere" size="0.04" mass="0.2" material="orange"
            contype="1" conaffinity="7" friction="1.5 0.01 0.001" condim="4"/>
    </body>
    <camera name="external" pos="1.5 -0.6 0.9" xyaxes="0.6207 0.784 0 -0.3065 0.2426 0.9204"
            fovy="50"/>
  </worldbody>

  <keyframe>
    <!-- arm (7), fingers (2, open), orange free joint (7); ctrl: 7 servos, gripper (open). -->
    <key name="home"
         qpos="0 -0.785398163 0 -2.35619449 0 1.570796327 0.785398163 0.055 0.055
               0.40 0.30 0.04 1 0 0 0"
         ctrl="0 0 0 0 0 0 0 0.055"/>
  </keyframe>
</mujoco>
