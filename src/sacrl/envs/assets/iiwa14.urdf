<?xml version="1.0"?>
<!-- Our own 7-DOF arm with the public KUKA LBR iiwa 14 kinematics, limits and link masses
     (the numbers as listed in the public iiwa14 URDF). Primitive shapes only: each link is one
     solid cylinder from its joint to the next, and its inertia is that cylinder's. No collision
     geometry (overlapping link collisions made the solver diverge), so no self-collision.
     Generated numbers: I_axis = m r^2 / 2, I_perp = m (3 r^2 + L^2) / 12 about the centre. -->
<robot name="iiwa14">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="orange"><color rgba="1.0 0.42 0.04 1"/></material>
  <link name="world"/>
  <joint name="iiwa_joint_world" type="fixed">
    <parent link="world"/><child link="iiwa_link_0"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/><mass value="5.0"/>
      <inertia ixx="0.016461" ixy="0" ixz="0" iyy="0.016461" iyz="0" izz="0.012250"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1575"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/><mass value="5.76"/>
      <inertia ixx="0.025767" ixy="0" ixz="0" iyy="0.025767" iyz="0" izz="0.012168"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2025"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.10225 0" rpy="0 0 0"/><mass value="6.35"/>
      <inertia ixx="0.028837" ixy="0" ixz="0" iyy="0.013414" iyz="0" izz="0.028837"/>
    </inertial>
    <visual>
      <origin xyz="0 0.10225 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2045"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.016695" ixy="0" ixz="0" iyy="0.016695" iyz="0" izz="0.006300"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0.09225 0" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.013078" ixy="0" ixz="0" iyy="0.006300" iyz="0" izz="0.013078"/>
    </inertial>
    <visual>
      <origin xyz="0 0.09225 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1845"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.016192" ixy="0" ixz="0" iyy="0.016192" iyz="0" izz="0.005294"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.0405 0" rpy="0 0 0"/><mass value="1.8"/>
      <inertia ixx="0.002109" ixy="0" ixz="0" iyy="0.002250" iyz="0" izz="0.002109"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0405 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.05" length="0.081"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.000682" ixy="0" ixz="0" iyy="0.000682" iyz="0" izz="0.000960"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.045"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="320" velocity="1.484"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963268 0 3.1415926536"/><axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="320" velocity="1.484"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963268 0 3.1415926536"/><axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="176" velocity="1.745"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963268 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="176" velocity="1.309"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963268 3.1415926536 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="110" velocity="2.269"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963268 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="40" velocity="2.356"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963268 3.1415926536 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.054" upper="3.054" effort="40" velocity="2.356"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- The end-effector point: the flange, 0.045 m past joint 7. -->
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/><child link="iiwa_link_ee"/><origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <!-- One simple transmission a joint: Drake makes a JointActuator with the effort limit. -->
  <transmission name="iiwa_joint_1_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_1"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_2_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_2"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_3_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_3"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_4_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_4"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_5_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_5"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_6_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_6"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_joint_7_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_7"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
