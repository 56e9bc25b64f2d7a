<!-- Test model: a whole scene whose first body is a table and whose second is a free box
     (declared before the arm, so its 7 qpos come first); the arm's position servos have a
     ctrlrange and NO torque limit anywhere (its .robot.toml gives tau_max). Written for
     reactive_dsl's tests. -->
<mujoco model="scene_table_first">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default>
    <default class="arm">
      <joint damping="1" armature="0.1"/>
      <geom contype="0" conaffinity="0"/>
      <general gaintype="fixed" biastype="affine" gainprm="3000" biasprm="0 -3000 -300"
               ctrlrange="-3 3"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1"/>
    <body name="table" pos="0.3 0.4 -0.025">
      <geom type="box" size="0.6 0.6 0.025"/>
    </body>
    <body name="box" pos="0.45 0.3 0.03">
      <freejoint/>
      <geom type="box" size="0.03 0.03 0.03" mass="0.1"/>
    </body>
    <body name="robot_base" pos="0 0.4 0" childclass="arm">
      <inertial pos="0 0 0.05" mass="4" diaginertia="0.02 0.02 0.02"/>
      <body name="link1" pos="0 0 0.1575">
        <inertial pos="0 0 0.1013" mass="4.0" diaginertia="0.01467 0.01467 0.00980"/>
        <joint name="joint1" axis="0 0 1" range="-2.96 2.96"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2025" size="0.07"/>
        <body name="link2" pos="0 0 0.2025">
          <inertial pos="0 0 0.1022" mass="4.0" diaginertia="0.01494 0.01494 0.00980"/>
          <joint name="joint2" axis="0 1 0" range="-2.09 2.09"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.2045" size="0.07"/>
          <body name="link3" pos="0 0 0.2045">
            <inertial pos="0 0 0.1077" mass="3.0" diaginertia="0.01261 0.01261 0.00540"/>
            <joint name="joint3" axis="0 0 1" range="-2.96 2.96"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.06"/>
            <body name="link4" pos="0 0 0.2155">
              <inertial pos="0 0 0.0922" mass="2.7" diaginertia="0.00866 0.00866 0.00486"/>
              <joint name="joint4" axis="0 -1 0" range="-2.09 2.09"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.1845" size="0.06"/>
              <body name="link5" pos="0 0 0.1845">
                <inertial pos="0 0 0.1077" mass="1.7" diaginertia="0.00758 0.00758 0.00213"/>
                <joint name="joint5" axis="0 0 1" range="-2.96 2.96"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.05"/>
                <body name="link6" pos="0 0 0.2155">
                  <inertial pos="0 0 0.0405" mass="1.8" diaginertia="0.00198 0.00198 0.00225"/>
                  <joint name="joint6" axis="0 1 0" range="-2.09 2.09"/>
                  <geom type="capsule" fromto="0 0 0 0 0 0.081" size="0.05"/>
                  <body name="link7" pos="0 0 0.081">
                    <inertial pos="0 0 0.0225" mass="0.5" diaginertia="0.00108 0.00108 0.00040"/>
                    <joint name="joint7" axis="0 0 1" range="-3.05 3.05"/>
                    <geom type="capsule" fromto="0 0 0 0 0 0.045" size="0.04"/>
                    <body name="hand" pos="0 0 0.045"><inertial pos="0 0 0.04" mass="0.6" diaginertia="0.001 0.001 0.001"/><site name="pinch_site" pos="0 0 0.1"/><camera name="wrist_cam" pos="0.05 0 0.05" xyaxes="1 0 0 0 -1 0" fovy="60" resolution="320 240"/></body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="a1" joint="joint1" class="arm"/>
    <general name="a2" joint="joint2" class="arm"/>
    <general name="a3" joint="joint3" class="arm"/>
    <general name="a4" joint="joint4" class="arm"/>
    <general name="a5" joint="joint5" class="arm"/>
    <general name="a6" joint="joint6" class="arm"/>
    <general name="a7" joint="joint7" class="arm"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0.45 0.3 0.03 1 0 0 0 0 0.6 0 -1.4 0 1.0 0"/>
  </keyframe>
</mujoco>
