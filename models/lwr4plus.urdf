<?xml version="1.0"?>
<!--
  KUKA LWR4+ (7-DoF lightweight arm) for pa-drake, authored from public figures.

  Sources of the numbers (see the project's fact sheet on the LWR4+):
    * Kinematics and joint limits: CentroEPiaggio/kuka-lwr `lwr_description`;
      DH pattern cross-checked with petercorke robotics-toolbox `mdl_LWR.m`
      (d = 0.3105, 0, 0.40, 0, 0.39, 0, 0.078 m; all a_i = 0).
    * Inertials: kuka-isir/rtt_lwr `lwr_description`, CAD-exported values from a commit
      before 7b97bd5 (later commits scaled some links for a test).
    * Total mass: KUKA's "approx. 16 kg". The CAD values sum to 13.6 kg (12.415 kg moving);
      the mass and inertia of the moving links 1-7 are scaled by 1.1913 so that the arm
      (base 1.21 kg + moving 14.79 kg) weighs 16.0 kg. The COMs are unchanged.
    * Shapes: link shells r = 0.06 m; pitch joints A2, A4 as discs r = 0.06 m, 0.19 m wide;
      base cylinder r = 0.08 m, 0.12 m high; wrist sphere r = 0.075 m; flange cylinder
      r = 0.04 m, 0.031 m long.
    * Joint damping: viscous 0.15 N·m·s/rad, the middle of the 0.1-0.2 N·m·s/rad used in
      simulations of this arm. Coulomb friction is not modelled.

  Frames: link_0 sits with its origin at the centre of the mounting face, z up along A1,
  x forward. Each link frame i sits on joint i with axes parallel to the base at q = 0
  (q = 0 points the arm straight up). link_7's origin is the centre of the flange face,
  z pointing out of the flange. Inertia tensors are about each link's COM in link axes.

  Joint limits (position +-deg, speed deg/s, torque N·m):
    A1 170/110/176, A2 120/110/176, A3 170/128/100, A4 120/128/100,
    A5 170/204/100, A6 120/184/38, A7 170/184/38.
  The effort limits become the actuators' effort limits in Drake.

  Collision filtering (adjacent links, links 5-7 and the tool) is declared by
  pa_drake.robot.plant.add_arm_world.
-->
<robot name="lwr4plus">
  <material name="lwr_orange"><color rgba="0.95 0.45 0.10 1"/></material>
  <material name="lwr_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.0006 0 0.0482" rpy="0 0 0"/>
      <mass value="1.21"/>
      <inertia ixx="0.00263" ixy="0" ixz="0" iyy="0.00281" iyz="0" izz="0.00307"/>
    </inertial>
    <visual name="link_0_visual_0">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.12"/></geometry>
      <material name="lwr_grey"/>
    </visual>
    <collision name="link_0_collision_0">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.102" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.919862" effort="176"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_1"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0.0233 0.1181" rpy="0 0 0"/>
      <mass value="2.74356"/>
      <inertia ixx="0.0185962" ixy="0" ixz="0" iyy="0.0182865" iyz="0.00380025" izz="0.00525363"/>
    </inertial>
    <visual name="link_1_visual_0">
      <origin xyz="0 0 0.10425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2085"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_1_collision_0">
      <origin xyz="0 0 0.10425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2085"/></geometry>
    </collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.919862" effort="176"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_2"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_2">
    <inertial>
      <origin xyz="0 -0.0327 0.0737" rpy="0 0 0"/>
      <mass value="2.74356"/>
      <inertia ixx="0.0169522" ixy="0" ixz="0" iyy="0.0168331" iyz="0.00271616" izz="0.00506303"/>
    </inertial>
    <visual name="link_2_visual_0">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.19"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_2_collision_0">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.19"/></geometry>
    </collision>
    <visual name="link_2_visual_1">
      <origin xyz="0 0 0.09575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1915"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_2_collision_1">
      <origin xyz="0 0 0.09575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1915"/></geometry>
    </collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.234021" effort="100"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_3"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_3">
    <inertial>
      <origin xyz="0 -0.0233 0.1182" rpy="0 0 0"/>
      <mass value="2.74356"/>
      <inertia ixx="0.0185962" ixy="0" ixz="0" iyy="0.0182865" iyz="-0.00380025" izz="0.00525363"/>
    </inertial>
    <visual name="link_3_visual_0">
      <origin xyz="0 0 0.10425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2085"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_3_collision_0">
      <origin xyz="0 0 0.10425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2085"/></geometry>
    </collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="2.234021" effort="100"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_4"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0.0327 0.0737" rpy="0 0 0"/>
      <mass value="2.74356"/>
      <inertia ixx="0.0169522" ixy="0" ixz="0" iyy="0.0168331" iyz="-0.00271616" izz="0.00506303"/>
    </inertial>
    <visual name="link_4_visual_0">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.19"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_4_collision_0">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.19"/></geometry>
    </collision>
    <visual name="link_4_visual_1">
      <origin xyz="0 0 0.09575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1915"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_4_collision_1">
      <origin xyz="0 0 0.09575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1915"/></geometry>
    </collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.560472" effort="100"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_5"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0.0208 0.0862" rpy="0 0 0"/>
      <mass value="1.90727"/>
      <inertia ixx="0.0104954" ixy="0" ixz="0" iyy="0.00969718" iyz="0.00310929" izz="0.00428868"/>
    </inertial>
    <visual name="link_5_visual_0">
      <origin xyz="0 0 0.09925" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1985"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_5_collision_0">
      <origin xyz="0 0 0.09925" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1985"/></geometry>
    </collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.1985" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="3.211406" effort="38"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_6"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_6">
    <inertial>
      <origin xyz="0 -0.0045 -0.003" rpy="0 0 0"/>
      <mass value="1.77861"/>
      <inertia ixx="0.00356199" ixy="0" ixz="0" iyy="0.0035739" iyz="-2.97825e-05" izz="0.00385981"/>
    </inertial>
    <visual name="link_6_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision name="link_6_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
    </collision>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.211406" effort="38"/>
    <dynamics damping="0.15"/>
  </joint>
  <transmission name="transmission_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor_7"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 -0.0158" rpy="0 0 0"/>
      <mass value="0.129852"/>
      <inertia ixx="4.97963e-05" ixy="0" ixz="0" iyy="4.97963e-05" iyz="0" izz="8.35101e-05"/>
    </inertial>
    <visual name="link_7_visual_0">
      <origin xyz="0 0 -0.0155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.031"/></geometry>
      <material name="lwr_grey"/>
    </visual>
    <collision name="link_7_collision_0">
      <origin xyz="0 0 -0.0155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.031"/></geometry>
    </collision>
  </link>
</robot>
