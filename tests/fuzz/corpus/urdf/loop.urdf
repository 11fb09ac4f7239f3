<robot name="loop">
  <link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="y" type="fixed"><parent link="b"/><child link="a"/></joint>
</robot>
