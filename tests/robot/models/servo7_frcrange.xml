<!-- Test model: position servos written as <general gainprm="Kp" biastype="affine"
     biasprm="0 -Kp -Kd">, each with a ctrlrange and no forcerange; the torque limits are the
     joints' actuatorfrcrange (as one published 7-DOF arm keeps them). Flange site
     "attachment_site", keyframe "home". Like a published model without its assets, it names a
     visual mesh and a texture whose files are not here. Written for reactive_dsl's tests. -->
<mujoco model="servo7_frcrange">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default>
    <default class="arm">
      <joint damping="1" armature="0.1"/>
      <geom contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
      <general gaintype="fixed" biastype="affine" gainprm="4500" biasprm="0 -4500 -450"/>
      <default class="big">
        <joint actuatorfrcrange="-87 87"/>
        <general ctrlrange="-2.9 2.9"/>
      </default>
      <default class="small">
        <joint actuatorfrcrange="-12 12"/>
        <general gainprm="2000" biasprm="0 -2000 -200" ctrlrange="-3 3"/>
      </default>
    </default>
  </default>
  <asset>
    <texture name="skin" file="textures/skin.png" type="2d"/>
    <material name="skin"><layer role="rgb" texture="skin"/></material>
    <mesh name="link1_visual" file="link1.obj"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <body name="base" childclass="arm">
      <inertial pos="0 0 0.05" mass="4" diaginertia="0.02 0.02 0.02"/>
      <geom type="cylinder" size="0.1 0.05" pos="0 0 0.05"/>
      <body name="link1" pos="0 0 0.1575">
        <inertial pos="0 0 0.1013" mass="4.0" diaginertia="0.01467 0.01467 0.00980"/>
        <joint name="joint1" class="big" axis="0 0 1" range="-2.96 2.96"/>
        <geom type="mesh" mesh="link1_visual" material="skin" group="2"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2025" size="0.07"/>
        <body name="link2" pos="0 0 0.2025">
          <inertial pos="0 0 0.1022" mass="4.0" diaginertia="0.01494 0.01494 0.00980"/>
          <joint name="joint2" class="big" axis="0 1 0" range="-2.09 2.09"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.2045" size="0.07"/>
          <body name="link3" pos="0 0 0.2045">
            <inertial pos="0 0 0.1077" mass="3.0" diaginertia="0.01261 0.01261 0.00540"/>
            <joint name="joint3" class="big" axis="0 0 1" range="-2.96 2.96"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.06"/>
            <body name="link4" pos="0 0 0.2155">
              <inertial pos="0 0 0.0922" mass="2.7" diaginertia="0.00866 0.00866 0.00486"/>
              <joint name="joint4" class="big" axis="0 -1 0" range="-2.09 2.09"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.1845" size="0.06"/>
              <body name="link5" pos="0 0 0.1845">
                <inertial pos="0 0 0.1077" mass="1.7" diaginertia="0.00758 0.00758 0.00213"/>
                <joint name="joint5" class="small" axis="0 0 1" range="-2.96 2.96"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.05"/>
                <body name="link6" pos="0 0 0.2155">
                  <inertial pos="0 0 0.0405" mass="1.8" diaginertia="0.00198 0.00198 0.00225"/>
                  <joint name="joint6" class="small" axis="0 1 0" range="-2.09 2.09"/>
                  <geom type="capsule" fromto="0 0 0 0 0 0.081" size="0.05"/>
                  <body name="link7" pos="0 0 0.081">
                    <inertial pos="0 0 0.0225" mass="0.5" diaginertia="0.00108 0.00108 0.00040"/>
                    <joint name="joint7" class="small" axis="0 0 1" range="-3.05 3.05"/>
                    <geom type="capsule" fromto="0 0 0 0 0 0.045" size="0.04"/>
                    <site name="attachment_site" pos="0 0 0.107"/>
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
    <general name="actuator1" joint="joint1" class="big"/>
    <general name="actuator2" joint="joint2" class="big"/>
    <general name="actuator3" joint="joint3" class="big"/>
    <general name="actuator4" joint="joint4" class="big"/>
    <general name="actuator5" joint="joint5" class="small"/>
    <general name="actuator6" joint="joint6" class="small"/>
    <general name="actuator7" joint="joint7" class="small"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.6 0 -1.4 0 1.0 0" ctrl="0 0.6 0 -1.4 0 1.0 0"/>
  </keyframe>
</mujoco>
