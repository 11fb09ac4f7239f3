<robot name="m">
  <link name="a"><visual><geometry><mesh filename="cube.obj" scale="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="b">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><geometry><mesh filename="package://fuzz/cube.stl"/></geometry></collision>
    <visual><geometry><sphere radius="0.03"/></geometry></visual>
  </link>
  <link name="c">
    <inertial><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="d"/>
  <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="5" velocity="1"/></joint>
  <joint name="spin" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/></joint>
  <joint name="weld" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0.1 0 0"/></joint>
</robot>
