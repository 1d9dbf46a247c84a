<?xml version="1.0"?>
<!-- A small mobile manipulator written for mrrtool's tests: the door arm of the thesis's ch. 4
     (turret J1, shoulder J2, elbow J3, wrist J4/J5 at one point, gripper) on a mobile base, with
     a fixed mount, a head joint off the arm chain, a prismatic finger and a mimic finger.
     Link lengths l1..l4 = 0.25, 0.35, 0.35, 0.15 m; arm mount 0.30 m ahead, 0.55 m up. -->
<robot name="door_bot">
  <link name="base_link"/>
  <link name="head"/>
  <link name="arm_mount"/>
  <link name="turret_link"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="wrist_link"/>
  <link name="hand"/>
  <link name="gripper_tip"/>
  <link name="finger_left"/>
  <link name="finger_right"/>

  <joint name="head_pan" type="revolute">
    <parent link="base_link"/>
    <child link="head"/>
    <origin xyz="0.1 0 1.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="5" velocity="2.0"/>
  </joint>
  <joint name="mount" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.30 0 0.55" rpy="0 0 0"/>
  </joint>
  <joint name="turret" type="continuous">
    <parent link="arm_mount"/>
    <child link="turret_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="202" velocity="1.5"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="202" velocity="1.2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <!-- the elbow frame turned 90 deg about z: the next offset is along its y axis -->
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.35 0 0" rpy="0 0 1.5707963267948966"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="151.5" velocity="1.2"/>
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_link"/>
    <origin xyz="0 -0.35 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="50.5" velocity="2.5"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_link"/>
    <child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.2" effort="50.5" velocity="2.5"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="hand"/>
    <child link="gripper_tip"/>
    <origin xyz="0 -0.15 0" rpy="0 0 0"/>
  </joint>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0 -0.1 0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0 -0.1 -0.02" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="finger_left_joint"/>
  </joint>
</robot>
