<!--
  7-DOF torque-controlled arm with the kinematics and dynamics of the Franka Emika Panda, plus a
  two-finger parallel-jaw gripper and an eye-in-hand camera. Written for reactive_dsl from
  published numbers only; primitive geoms, no meshes. This arm-only file is what Pinocchio parses
  (buildModelFromMJCF); scene.xml includes it for MuJoCo.

  Sources
  - Kinematics (modified DH: a, d, alpha) and joint limits (position, velocity, acceleration,
    torque): Franka Emika, "Panda - Robot and interface specifications" (FCI documentation,
    "Control parameters specifications"). Body i is placed in body i-1 by
    Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Trans_z(d_i), i.e. pos = (a, -d sin(alpha), d cos(alpha)).
      a     = 0, 0, 0, 0.0825, -0.0825, 0, 0.088, (flange) 0          m
      d     = 0.333, 0, 0.316, 0, 0.384, 0, 0, (flange) 0.107           m
      alpha = 0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2, (flange) 0
  - Link masses, centres of mass and inertia tensors (link frames = the DH frames above):
    the physically feasible set of C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano,
    A. De Luca, "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of
    Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019.
  - Coulomb friction (frictionloss): half the saturation amplitude phi_1 of the sigmoidal
    friction model identified in the same paper, i.e. the symmetric Coulomb part of
    phi_1 / (1 + exp(-phi_2 (dq + phi_3))), rounded to 0.01 N m.
  - Viscous damping and armature are modelling choices, not identified values: a small viscous
    term (0.5 / 0.2 N m s/rad) and a reflected rotor inertia (0.1 / 0.05 kg m^2) that keeps
    the light wrist well conditioned at 1 kHz. Pinocchio reads both (model.damping,
    model.armature), so the controller's model and the plant agree.
  - Gripper: a generic parallel jaw (not the Franka Hand's 2 x 40 mm stroke): two slide joints,
    0 to 55 mm each (110 mm opening), coupled by an equality, driven by one position actuator;
    0.73 kg hand (Franka Hand datasheet), TCP 0.1034 m beyond the flange (Franka datasheet).

  Sites: tcp (between the fingertips, z = approach), elbow (link 4 at joint 4), camera (OpenCV
  convention: z along the optical axis, x right, y down; the <camera> of the same name sits at
  the same pose, turned by pi about x as MuJoCo cameras look along -z). Camera: 320 x 240 px,
  vertical field of view 60 deg (focal length 207.8 px), mounted 60 mm off the hand axis, 50 mm
  above the flange plane of the hand, tilted 8 deg towards the fingertips.

  Custom numerics reactive_dsl reads: dq_max (rad/s), ddq_max (rad/s^2), one per arm joint.
  Torque limits are the actuators' ctrlrange (gear 1).
-->
<mujoco model="panda_arm">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <numeric name="dq_max" data="2.1750 2.1750 2.1750 2.1750 2.6100 2.6100 2.6100"/>
    <numeric name="ddq_max" data="15 7.5 10 12.5 15 20 20"/>
  </custom>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" armature="0.1" damping="0.5"/>
      <geom type="capsule" contype="2" conaffinity="1" rgba="0.92 0.92 0.95 1" group="1"
            density="0"/>
      <default class="wrist">
        <joint armature="0.05" damping="0.2"/>
      </default>
    </default>
    <default class="finger">
      <joint type="slide" axis="0 1 0" range="0 0.055" damping="5" armature="0.01"/>
      <geom type="box" contype="4" conaffinity="1" friction="1.5 0.01 0.001" solref="0.005 1"
            rgba="0.15 0.15 0.17 1" density="0" condim="4"/>
    </default>
  </default>

  <worldbody>
    <!-- Base on the table top, offset in y so the start pose lies 0.2 m beyond the wall y = 0.2. -->
    <body name="link0" pos="0 0.4 0" childclass="arm">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769"
                fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
      <geom type="cylinder" pos="0 0 0.07" size="0.075 0.07" rgba="0.2 0.2 0.22 1"/>
      <body name="link1" pos="0 0 0.333">
        <inertial pos="3.875e-03 2.081e-03 -4.762e-02" mass="4.970684"
                  fullinertia="7.0337e-01 7.0661e-01 9.1170e-03 -1.3900e-04 6.7720e-03 1.9169e-02"/>
        <joint name="joint1" range="-2.8973 2.8973" frictionloss="0.27"/>
        <geom fromto="0 0 -0.17 0 0 -0.06" size="0.06"/>
        <geom fromto="0 0.06 0 0 -0.06 0" size="0.06"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <inertial pos="-3.141e-03 -2.872e-02 3.495e-03" mass="0.646926"
                    fullinertia="7.9620e-03 2.8110e-02 2.5995e-02 -3.9250e-03 1.0254e-02 7.0400e-04"/>
          <joint name="joint2" range="-1.7628 1.7628" frictionloss="0.44"/>
          <geom fromto="0 -0.02 0 0 -0.2 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="2.7518e-02 3.9252e-02 -6.6502e-02" mass="3.228604"
                      fullinertia="3.7242e-02 3.6155e-02 1.0830e-02 -4.7610e-03 -1.1396e-02 -1.2805e-02"/>
            <joint name="joint3" range="-2.8973 2.8973" frictionloss="0.32"/>
            <geom fromto="0 0 -0.13 0 0 -0.05" size="0.055"/>
            <geom fromto="0.0825 0 -0.06 0.0825 0 0.05" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <inertial pos="-5.317e-02 1.04419e-01 2.7454e-02" mass="3.587895"
                        fullinertia="2.5853e-02 1.9552e-02 2.8323e-02 7.7960e-03 -1.3320e-03 8.6410e-03"/>
              <joint name="joint4" range="-3.0718 -0.0698" frictionloss="0.64"/>
              <geom fromto="0 0 0.06 0 0 -0.06" size="0.055"/>
              <geom fromto="-0.01 0.02 0 -0.0825 0.11 0" size="0.055"/>
              <site name="elbow" pos="0 0 0" size="0.015" rgba="0.1 0.6 1 1" group="2"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="-1.1953e-02 4.1065e-02 -3.8437e-02" mass="1.225946"
                          fullinertia="3.5549e-02 2.9474e-02 8.6270e-03 -2.1170e-03 -4.0370e-03 2.2900e-04"/>
                <joint name="joint5" class="wrist" range="-2.8973 2.8973" frictionloss="0.42"/>
                <geom fromto="0 0 -0.27 0 0 -0.08" size="0.05"/>
                <geom fromto="0 0.08 -0.2 0 0.08 -0.05" size="0.035"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="6.0149e-02 -1.4117e-02 -1.0517e-02" mass="1.666555"
                            fullinertia="1.9640e-03 4.3540e-03 5.4330e-03 1.0900e-04 -1.1580e-03 3.4100e-04"/>
                  <joint name="joint6" class="wrist" range="-0.0175 3.7525" frictionloss="0.15"/>
                  <geom fromto="0 0 -0.04 0 0 0.02" size="0.05"/>
                  <geom fromto="0.088 0 -0.02 0.088 0 0.03" size="0.045"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="1.0517e-02 -4.252e-03 6.1597e-02" mass="0.735522"
                              fullinertia="1.2516e-02 1.0027e-02 4.8150e-03 -4.2800e-04 -1.1960e-03 -7.4100e-04"/>
                    <joint name="joint7" class="wrist" range="-2.8973 2.8973" frictionloss="0.28"/>
                    <geom type="cylinder" pos="0 0 0.06" size="0.045 0.035" rgba="0.2 0.2 0.22 1"/>
                    <!-- Hand at the flange, turned by -pi/4 about z as on the real arm. -->
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.0025 0.0007 0.0025"/>
                      <geom type="box" pos="0 0 0.03" size="0.025 0.085 0.03"
                            rgba="0.92 0.92 0.95 1"/>
                      <geom type="cylinder" pos="0.06 0 0.04" size="0.018 0.012"
                            rgba="0.1 0.1 0.1 1"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.008" rgba="1 0.2 0.2 1" group="2"/>
                      <site name="camera" pos="0.06 0 0.05"
                            quat="0.7053843 -0.04932528 -0.04932528 0.7053843"
                            size="0.01" rgba="0.2 1 0.2 1" group="2"/>
                      <camera name="camera" pos="0.06 0 0.05"
                              quat="0.04932528 0.7053843 0.7053843 0.04932528"
                              fovy="60" resolution="320 240"/>
                      <body name="finger_left" pos="0 0 0.0584">
                        <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 8e-07"/>
                        <joint name="finger_left" class="finger"/>
                        <geom class="finger" pos="0 0.008 0.0325" size="0.01 0.008 0.0275"/>
                      </body>
                      <body name="finger_right" pos="0 0 0.0584">
                        <inertial pos="0 -0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 8e-07"/>
                        <joint name="finger_right" class="finger" axis="0 -1 0"/>
                        <geom class="finger" pos="0 -0.008 0.0325" size="0.01 0.008 0.0275"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint joint1="finger_left" joint2="finger_right" solref="0.005 1"/>
  </equality>

  <!-- Axis servos: force = ctrl - Kp q - Kd dq (biastype affine) with ctrl = tau_ff + Kp q_ref
       + Kd dq_ref, so the whole servo law is saturated at forcerange = +-tau_max (datasheet).
       The Sim reads its gains from biasprm (and rewrites them if given others); these are the
       defaults (libfranka joint impedance example: 600 600 600 600 250 150 50 N m/rad,
       50 50 50 50 30 25 15 N m s/rad). -->
  <actuator>
    <general name="joint1" joint="joint1" gainprm="1" biastype="affine" biasprm="0 -600 -50"
             forcerange="-87 87"/>
    <general name="joint2" joint="joint2" gainprm="1" biastype="affine" biasprm="0 -600 -50"
             forcerange="-87 87"/>
    <general name="joint3" joint="joint3" gainprm="1" biastype="affine" biasprm="0 -600 -50"
             forcerange="-87 87"/>
    <general name="joint4" joint="joint4" gainprm="1" biastype="affine" biasprm="0 -600 -50"
             forcerange="-87 87"/>
    <general name="joint5" joint="joint5" gainprm="1" biastype="affine" biasprm="0 -250 -30"
             forcerange="-12 12"/>
    <general name="joint6" joint="joint6" gainprm="1" biastype="affine" biasprm="0 -150 -25"
             forcerange="-12 12"/>
    <general name="joint7" joint="joint7" gainprm="1" biastype="affine" biasprm="0 -50 -15"
             forcerange="-12 12"/>
    <position name="gripper" joint="finger_left" kp="600" ctrlrange="0 0.055"
              forcerange="-70 70"/>
  </actuator>

  <!-- What the robot measures, and all the Sim reports as measured state: joint encoders,
       joint velocities, motor torques (the servo's actuator force after saturation), finger
       positions. Never contact forces. -->
  <sensor>
    <jointpos name="q_joint1" joint="joint1"/>
    <jointpos name="q_joint2" joint="joint2"/>
    <jointpos name="q_joint3" joint="joint3"/>
    <jointpos name="q_joint4" joint="joint4"/>
    <jointpos name="q_joint5" joint="joint5"/>
    <jointpos name="q_joint6" joint="joint6"/>
    <jointpos name="q_joint7" joint="joint7"/>
    <jointvel name="dq_joint1" joint="joint1"/>
    <jointvel name="dq_joint2" joint="joint2"/>
    <jointvel name="dq_joint3" joint="joint3"/>
    <jointvel name="dq_joint4" joint="joint4"/>
    <jointvel name="dq_joint5" joint="joint5"/>
    <jointvel name="dq_joint6" joint="joint6"/>
    <jointvel name="dq_joint7" joint="joint7"/>
    <actuatorfrc name="tau_joint1" actuator="joint1"/>
    <actuatorfrc name="tau_joint2" actuator="joint2"/>
    <actuatorfrc name="tau_joint3" actuator="joint3"/>
    <actuatorfrc name="tau_joint4" actuator="joint4"/>
    <actuatorfrc name="tau_joint5" actuator="joint5"/>
    <actuatorfrc name="tau_joint6" actuator="joint6"/>
    <actuatorfrc name="tau_joint7" actuator="joint7"/>
    <jointpos name="q_finger_left" joint="finger_left"/>
    <jointpos name="q_finger_right" joint="finger_right"/>
  </sensor>
</mujoco>
