<!-- Test model: 6 joints driven by <position kp=...> with kv = 0 (no servo damping; the
     joints carry damping), a ctrlrange from a top-level default class and forcerange; no
     sites at all (the TCP is a body). Written for reactive_dsl's tests. -->
<mujoco model="position6_kv0">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint axis="0 1 0" range="-6.28 6.28"/>
    <position ctrlrange="-6.28 6.28"/>
    <geom contype="0" conaffinity="0"/>
    <default class="size3">
      <joint armature="0.1" damping="200"/>
      <position kp="3500" forcerange="-150 150"/>
    </default>
    <default class="size1">
      <joint armature="0.1" damping="15"/>
      <position kp="3000" forcerange="-28 28"/>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0.4 0" quat="1 0 0 1">
      <inertial pos="0 0 0" mass="4" diaginertia="0.0044 0.0044 0.0072"/>
      <body name="shoulder_link" pos="0 0 0.163">
        <inertial pos="0 0 0.0500" mass="3.7" diaginertia="0.00408 0.00408 0.00666"/>
        <joint name="joint1" class="size3" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.06"/>
        <body name="upper_arm_link" pos="0 0.138 0">
          <inertial pos="0 0 0.2125" mass="8.4" diaginertia="0.12744 0.12744 0.01050"/>
          <joint name="joint2" class="size3" axis="0 1 0" range="-6.28 6.28"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.425" size="0.05"/>
          <body name="forearm_link" pos="0 -0.131 0.425">
            <inertial pos="0 0 0.1960" mass="2.3" diaginertia="0.03045 0.03045 0.00184"/>
            <joint name="joint3" class="size3" axis="0 1 0" range="-3.14 3.14"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.392" size="0.04"/>
            <body name="wrist_1_link" pos="0 0 0.392">
              <inertial pos="0 0 0.0500" mass="1.2" diaginertia="0.00200 0.00200 0.00096"/>
              <joint name="joint4" class="size1" axis="0 1 0" range="-6.28 6.28"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.04"/>
              <body name="wrist_2_link" pos="0 0.127 0">
                <inertial pos="0 0 0.0500" mass="1.2" diaginertia="0.00200 0.00200 0.00096"/>
                <joint name="joint5" class="size1" axis="0 0 1" range="-6.28 6.28"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.04"/>
                <body name="wrist_3_link" pos="0 0 0.1">
                  <inertial pos="0 0 0.0250" mass="0.2" diaginertia="0.00104 0.00104 0.00016"/>
                  <joint name="joint6" class="size1" axis="0 1 0" range="-6.28 6.28"/>
                  <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.04"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position class="size3" name="a1" joint="joint1"/>
    <position class="size3" name="a2" joint="joint2"/>
    <position class="size3" name="a3" joint="joint3"/>
    <position class="size1" name="a4" joint="joint4"/>
    <position class="size1" name="a5" joint="joint5"/>
    <position class="size1" name="a6" joint="joint6"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 -1.2 1.6 -1.9 -1.5708 0" ctrl="0 -1.2 1.6 -1.9 -1.5708 0"/>
  </keyframe>
</mujoco>
