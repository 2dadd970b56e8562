<?xml version="1.0"?>
<!-- A Panda laid out as Franka's description package is (meshes by package://, fingers, no TCP link),
     written for safehri by robots/gen_panda_mesh.py; sources in robots/README.md -->
<robot name="panda">
  <material name="grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="blue"><color rgba="0.35 0.55 0.8 1"/></material>
  <material name="wood"><color rgba="0.7 0.55 0.35 1"/></material>
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.023162166 0.0 0.062279278" rpy="0 0 0"/>
      <mass value="2.8"/>
      <inertia ixx="0.00976116" ixy="0" ixz="-0.000796361" iyy="0.0116098" iyz="0" izz="0.0134228"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link0.obj"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link0.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0.0 0.0 -0.098" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.0166932" ixy="0" ixz="0" iyy="0.0166932" iyz="0" izz="0.0121782"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link1.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link1.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link2">
    <inertial>
      <origin xyz="0.0 -0.043366278 0.0" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.00343626" ixy="0" ixz="0" iyy="0.00156445" iyz="0" izz="0.00332796"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link2.obj"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link2.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.017093853 0.0 -0.031915394" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.0115026" ixy="0" ixz="-0.00176139" iyy="0.0138957" iyz="0" izz="0.00879537"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link3.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link3.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.024280504 0.032668315 0.0" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.0133489" ixy="0.00439236" ixz="0" iyy="0.0107037" iyz="0" izz="0.0160938"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link4.obj"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link4.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link5">
    <inertial>
      <origin xyz="0.0 0.01374356 -0.150853463" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.00756127" ixy="0" ixz="0" iyy="0.00661341" iyz="0.000541633" izz="0.00286873"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link5.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link5.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.020781759 0.0 0.0" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.0028307" ixy="0" ixz="0" iyy="0.00439206" iyz="0" izz="0.00412824"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link6.obj"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link6.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.0 0.0 0.075" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.000710759" ixy="0" ixz="0" iyy="0.000710759" iyz="0" izz="0.000919402"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link7.obj"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/link7.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_link8"/>
  <link name="panda_hand">
    <inertial>
      <origin xyz="0.0 0.0 0.033" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.00269832" ixy="0" ixz="0" iyy="0.00048399" iyz="0" izz="0.00265233"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/hand.obj"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/hand.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0.0 0.01 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="4.145e-06" ixy="0" ixz="0" iyy="4.145e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/finger_left.obj"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/finger_left.obj"/></geometry>
    </collision>
  </link>
  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0.0 -0.01 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="4.145e-06" ixy="0" ixz="0" iyy="4.145e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/finger_right.obj"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://panda_mesh_description/meshes/collision/finger_right.obj"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0.0 0.0 0.333" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87.0"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0.0 -0.316 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87.0"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0.0" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12.0"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0.0 0.0 0.107" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 -0.785398163"/>
  </joint>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0.0 0.0 0.0584" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="20.0"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0.0 0.0 0.0584" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1 0.0"/>
    <limit lower="0.0" upper="0.04" velocity="0.2" effort="20.0"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
</robot>
