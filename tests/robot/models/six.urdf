<robot name="six_urdf">
  <link name="base_link"><visual><geometry><mesh filename="package://six/meshes/base.stl"/></geometry></visual></link>
  <link name="shoulder_link"><inertial><origin xyz="0 0 0.050"/><mass value="3.7"/><inertia ixx="0.00408" iyy="0.00408" izz="0.00666" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/shoulder_link.stl"/></geometry></collision></link>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="shoulder_link"/><origin xyz="0 0 0.163"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="150" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="upper_arm_link"><inertial><origin xyz="0 0 0.212"/><mass value="8.4"/><inertia ixx="0.12744" iyy="0.12744" izz="0.01050" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/upper_arm_link.stl"/></geometry></collision></link>
  <joint name="joint2" type="revolute"><parent link="shoulder_link"/><child link="upper_arm_link"/><origin xyz="0 0.138 0"/><axis xyz="0 1 0"/><limit lower="-6.28" upper="6.28" effort="150" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="forearm_link"><inertial><origin xyz="0 0 0.196"/><mass value="2.3"/><inertia ixx="0.03045" iyy="0.03045" izz="0.00184" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/forearm_link.stl"/></geometry></collision></link>
  <joint name="joint3" type="revolute"><parent link="upper_arm_link"/><child link="forearm_link"/><origin xyz="0 -0.131 0.425"/><axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="150" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="wrist_1_link"><inertial><origin xyz="0 0 0.050"/><mass value="1.2"/><inertia ixx="0.00200" iyy="0.00200" izz="0.00096" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/wrist_1_link.stl"/></geometry></collision></link>
  <joint name="joint4" type="revolute"><parent link="forearm_link"/><child link="wrist_1_link"/><origin xyz="0 0 0.392"/><axis xyz="0 1 0"/><limit lower="-6.28" upper="6.28" effort="28" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="wrist_2_link"><inertial><origin xyz="0 0 0.050"/><mass value="1.2"/><inertia ixx="0.00200" iyy="0.00200" izz="0.00096" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/wrist_2_link.stl"/></geometry></collision></link>
  <joint name="joint5" type="revolute"><parent link="wrist_1_link"/><child link="wrist_2_link"/><origin xyz="0 0.127 0"/><axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="28" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="wrist_3_link"><inertial><origin xyz="0 0 0.025"/><mass value="0.2"/><inertia ixx="0.00104" iyy="0.00104" izz="0.00016" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry><mesh filename="meshes/wrist_3_link.stl"/></geometry></collision></link>
  <joint name="joint6" type="revolute"><parent link="wrist_2_link"/><child link="wrist_3_link"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-6.28" upper="6.28" effort="28" velocity="3.14"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="tool0"/>
  <joint name="flange" type="fixed"><parent link="wrist_3_link"/><child link="tool0"/><origin xyz="0 0.1 0"/></joint>
</robot>
