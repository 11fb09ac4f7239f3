<?xml version="1.0"?>
<!-- AUBO-i5, written for AACHER from public facts (joint origins, limits, masses, centres of mass and
     principal inertias of the public aubo_description). Every joint turns about its local z.
     wrist3_Link's origin is the tool flange: at q = 0 it is at (0, -0.2155, 1.0085) m, z pointing -y.
     Position limits +-3.04 rad (the controller's +-175 deg less a margin). Meshes: make_meshes.py.
     The base mass is public; its centre of mass and inertia are those of a solid 0.08 x 0.11 m cylinder. -->
<robot name="aubo_i5">
  <material name="aubo_white"><color rgba="0.9 0.9 0.9 1"/></material>
  <material name="aubo_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <mass value="1.53902"/>
      <inertia ixx="0.00401" ixy="0" ixz="0" iyy="0.00401" iyz="0" izz="0.004925"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="shoulder_Link">
    <inertial>
      <origin xyz="-1e-05 0.001807 -0.013854" rpy="0 0 0"/>
      <mass value="4.848581"/>
      <inertia ixx="0.011842" ixy="0" ixz="0" iyy="0.0118" iyz="0" izz="0.008103"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="upperArm_Link">
    <inertial>
      <origin xyz="0.204 0 0.006603" rpy="0 0 0"/>
      <mass value="10.836261"/>
      <inertia ixx="0.026024" ixy="0" ixz="0" iyy="0.432805" iyz="0" izz="0.425155"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="foreArm_Link">
    <inertial>
      <origin xyz="0.264626 -2e-05 0.093611" rpy="0 0 0"/>
      <mass value="2.849168"/>
      <inertia ixx="0.003634" ixy="0" ixz="0" iyy="0.065327" iyz="0" izz="0.064676"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="wrist1_Link">
    <inertial>
      <origin xyz="3.8e-05 0.011278 -0.001539" rpy="0 0 0"/>
      <mass value="1.628022"/>
      <inertia ixx="0.001951" ixy="0" ixz="0" iyy="0.001154" iyz="0" izz="0.001931"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="wrist2_Link">
    <inertial>
      <origin xyz="-3.8e-05 -0.011278 -0.001539" rpy="0 0 0"/>
      <mass value="1.628022"/>
      <inertia ixx="0.001951" ixy="0" ixz="0" iyy="0.001154" iyz="0" izz="0.001931"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <link name="wrist3_Link">
    <inertial>
      <origin xyz="2.2e-05 0.0006 -0.017081" rpy="0 0 0"/>
      <mass value="0.1978"/>
      <inertia ixx="0.000118" ixy="0" ixz="0" iyy="0.000112" iyz="0" izz="0.000184"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
      <material name="aubo_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="cube.obj"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_Link"/>
    <origin xyz="0 0 0.122" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="133" velocity="2.5964"/>
  </joint>
  <joint name="upperArm_joint" type="revolute">
    <parent link="shoulder_Link"/>
    <child link="upperArm_Link"/>
    <origin xyz="0 0.1215 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="133" velocity="2.5964"/>
  </joint>
  <joint name="foreArm_joint" type="revolute">
    <parent link="upperArm_Link"/>
    <child link="foreArm_Link"/>
    <origin xyz="0.408 0 0" rpy="-3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="133" velocity="2.5964"/>
  </joint>
  <joint name="wrist1_joint" type="revolute">
    <parent link="foreArm_Link"/>
    <child link="wrist1_Link"/>
    <origin xyz="0.376 0 0" rpy="3.141592653589793 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="13.5" velocity="3.1105"/>
  </joint>
  <joint name="wrist2_joint" type="revolute">
    <parent link="wrist1_Link"/>
    <child link="wrist2_Link"/>
    <origin xyz="0 0.1025 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="13.5" velocity="3.1105"/>
  </joint>
  <joint name="wrist3_joint" type="revolute">
    <parent link="wrist2_Link"/>
    <child link="wrist3_Link"/>
    <origin xyz="0 -0.094 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.04" upper="3.04" effort="13.5" velocity="3.1105"/>
  </joint>
</robot>
