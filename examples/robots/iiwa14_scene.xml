<!--
  A second arm for `--robot`: a 7-DOF arm with the kinematics and limits of the KUKA LBR iiwa 14
  R820, primitive geoms, in a scene like the bundled one (table top z = 0, an orange on it).

  Sources (public facts):
  - Kinematics: link offsets 0.36 (base to joint 2), 0.42 (joint 2 to 4), 0.40 (joint 4 to 6),
    0.126 (joint 6 to flange) m; axes z, y, z, -y, z, y, z at zero (arm straight up).
    Position limits +-170, +-120, +-170, +-120, +-170, +-120, +-175 deg; velocity limits 85,
    85, 100, 75, 130, 135, 135 deg/s; torque limits 320, 320, 176, 176, 110, 40, 40 N m
    (KUKA LBR iiwa specification).
  - Link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg (the iiwa_description URDF of the ROS
    iiwa_stack); inertias here are from the capsule geoms (inertiafromgeom), an approximation.
  - Friction and damping are modelling choices, as for the bundled arm.
  No gripper: use `reach`/`track`. The tool body is called `hand`, where the built-in `push`
  scenario acts. Frames: sites `tcp` (0.12 m beyond the flange, z = approach),
  `elbow` (joint 4), and the MuJoCo camera `eye` (turned into OpenCV axes by the loader).
  Frame names for rtask are in iiwa14_scene.robot.toml beside this file.
-->
<mujoco model="iiwa14_scene">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <visual><global offwidth="1280" offheight="960"/></visual>

  <custom>
    <numeric name="dq_max" data="1.4835 1.4835 1.7453 1.309 2.2689 2.3562 2.3562"/>
    <numeric name="ddq_max" data="10 10 10 10 15 15 20"/>
    <text name="designated_object" data="orange"/>
  </custom>

  <default>
    <joint damping="0.5" armature="0.1" frictionloss="0.3"/>
    <geom type="capsule" rgba="0.9 0.5 0.1 1" contype="0" conaffinity="0" density="1200"/>
  </default>

  <worldbody>
    <light pos="0.4 0.3 2" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" rgba="0.3 0.33 0.4 1"
          contype="1" conaffinity="7"/>
    <body name="base" pos="0 0.4 0">
      <geom type="cylinder" size="0.1 0.05" pos="0 0 0.05" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="0 0 0.1575">
        <joint name="a1" axis="0 0 1" range="-2.967 2.967"/>
        <geom fromto="0 0 0 0 0 0.2025" size="0.07" mass="4"/>
        <body name="link2" pos="0 0 0.2025">
          <joint name="a2" axis="0 1 0" range="-2.094 2.094"/>
          <geom fromto="0 0 0 0 0 0.2045" size="0.07" mass="4"/>
          <body name="link3" pos="0 0 0.2045">
            <joint name="a3" axis="0 0 1" range="-2.967 2.967"/>
            <geom fromto="0 0 0 0 0 0.2155" size="0.06" mass="3"/>
            <body name="link4" pos="0 0 0.2155">
              <joint name="a4" axis="0 -1 0" range="-2.094 2.094"/>
              <site name="elbow" size="0.01"/>
              <geom fromto="0 0 0 0 0 0.1845" size="0.06" mass="2.7"/>
              <body name="link5" pos="0 0 0.1845">
                <joint name="a5" axis="0 0 1" range="-2.967 2.967"/>
                <geom fromto="0 0 0 0 0 0.2155" size="0.05" mass="1.7"/>
                <body name="link6" pos="0 0 0.2155">
                  <joint name="a6" axis="0 1 0" range="-2.094 2.094"/>
                  <geom fromto="0 0 0 0 0 0.081" size="0.05" mass="1.8"/>
                  <body name="link7" pos="0 0 0.081">
                    <joint name="a7" axis="0 0 1" range="-3.054 3.054" damping="0.2"
                           armature="0.05" frictionloss="0.1"/>
                    <geom type="cylinder" size="0.04 0.0225" pos="0 0 0.0225" mass="0.3"/>
                    <body name="hand" pos="0 0 0.045">
                      <geom type="box" size="0.03 0.03 0.05" pos="0 0 0.05" mass="0.5"
                            rgba="0.2 0.2 0.2 1"/>
                      <site name="tcp" pos="0 0 0.12" size="0.01"/>
                      <camera name="eye" pos="0.06 0 0.06" xyaxes="1 0 0 0 -1 0" fovy="60"
                              resolution="320 240"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <geom name="table" type="box" pos="0.3 0.4 -0.025" size="0.6 0.6 0.025" rgba="0.55 0.56 0.6 1"
          contype="1" conaffinity="7"/>
    <body name="orange" pos="0.45 0.3 0.04">
      <freejoint name="orange"/>
      <geom name="orange" type="sphere" size="0.04" mass="0.2" rgba="1 0.45 0 1"
            contype="1" conaffinity="7"/>
    </body>
    <camera name="external" pos="1.5 -0.6 0.9" xyaxes="0.6207 0.784 0 -0.3065 0.2426 0.9204"
            fovy="50"/>
  </worldbody>

  <actuator>
    <general name="a1" joint="a1" gainprm="1" biastype="affine" biasprm="0 -800 -60" forcerange="-320 320"/>
    <general name="a2" joint="a2" gainprm="1" biastype="affine" biasprm="0 -800 -60" forcerange="-320 320"/>
    <general name="a3" joint="a3" gainprm="1" biastype="affine" biasprm="0 -600 -50" forcerange="-176 176"/>
    <general name="a4" joint="a4" gainprm="1" biastype="affine" biasprm="0 -600 -50" forcerange="-176 176"/>
    <general name="a5" joint="a5" gainprm="1" biastype="affine" biasprm="0 -300 -30" forcerange="-110 110"/>
    <general name="a6" joint="a6" gainprm="1" biastype="affine" biasprm="0 -150 -20" forcerange="-40 40"/>
    <general name="a7" joint="a7" gainprm="1" biastype="affine" biasprm="0 -80 -10" forcerange="-40 40"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.35 0 -1.6 0 1.2 0  0.45 0.3 0.04 1 0 0 0"/>
  </keyframe>
</mujoco>
