<!-- Test model: velocity actuators (<velocity kv=...>, forcerange) on joints 1-6 and an
     integrated-velocity actuator (<intvelocity kp=...>) on joint 7; a "pinch_site" on a hand
     mounted on a flange body (two rigid bodies in a row, as published hands are).
     Written for reactive_dsl's tests. -->
<mujoco model="velocity7">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint damping="0.5" armature="0.1"/>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="base" pos="0 0.4 0">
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
                    <body name="flange" pos="0 0 0.025"><body name="hand" pos="0 0 0.02" quat="0.9238795 0 0 -0.3826834"><inertial pos="0 0 0.04" mass="0.6" diaginertia="0.001 0.001 0.001"/><site name="pinch_site" pos="0 0 0.1"/></body></body>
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
    <velocity name="v1" joint="joint1" kv="60" forcerange="-120 120"/>
    <velocity name="v2" joint="joint2" kv="60" forcerange="-120 120"/>
    <velocity name="v3" joint="joint3" kv="60" forcerange="-120 120"/>
    <velocity name="v4" joint="joint4" kv="60" forcerange="-120 120"/>
    <velocity name="v5" joint="joint5" kv="20" forcerange="-30 30"/>
    <velocity name="v6" joint="joint6" kv="20" forcerange="-30 30"/>
    <intvelocity name="v7" joint="joint7" kp="300" actrange="-3 3" forcerange="-30 30"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.6 0 -1.4 0 1.0 0" act="0"/>
  </keyframe>
</mujoco>
