<!-- A stand-in for Gymnasium-Robotics' Fetch models, written for the mujoco_fetch plugin's tests: it has the
     names the plugin looks up (the base's three slides, a mocap welded to robot0:gripper_link, the grip site, two
     finger joints with position actuators, object0) but no arm: the gripper is a free body held by the weld.
     Its gripper starts where Fetch's grip site starts, so the plugin's start offsets put it above the table, which
     is large enough for every task's object start. -->
<mujoco model="fetch_standin">
  <compiler angle="radian" coordinate="local"/>
  <option timestep="0.002"/>
  <default>
    <default class="finger">
      <joint type="slide" range="0 0.05" limited="true" armature="100" damping="1000"/>
      <geom type="box" size="0.0385 0.007 0.0135" condim="4" friction="1 0.05 0.01"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor0" type="plane" pos="0.8 0.75 0" size="0.85 0.7 1"/>
    <body name="robot0:mocap" mocap="true" pos="0 0 0"/>
    <body name="robot0:base_link" pos="0 0 0">
      <joint name="robot0:slide0" type="slide" axis="1 0 0" armature="0.0001" damping="1e+11"/>
      <joint name="robot0:slide1" type="slide" axis="0 1 0" armature="0.0001" damping="1e+11"/>
      <joint name="robot0:slide2" type="slide" axis="0 0 1" armature="0.0001" damping="1e+11"/>
      <geom type="sphere" size="0.05" contype="0" conaffinity="0" mass="10"/>
    </body>
    <body name="robot0:gripper_link" pos="1.82 0.744 0.766">
      <freejoint/>
      <geom type="box" size="0.02 0.06 0.03" pos="-0.055 0 0" mass="1"/>
      <site name="robot0:grip" pos="0.02 0 0" size="0.02"/>
      <body name="robot0:r_gripper_finger_link" pos="0 0.0159 0" childclass="finger">
        <joint name="robot0:r_gripper_finger_joint" axis="0 1 0"/>
        <geom pos="0 -0.008 0" mass="0.1"/>
      </body>
      <body name="robot0:l_gripper_finger_link" pos="0 -0.0159 0" childclass="finger">
        <joint name="robot0:l_gripper_finger_joint" axis="0 -1 0"/>
        <geom pos="0 0.008 0" mass="0.1"/>
      </body>
    </body>
    <body name="table0" pos="1.35 0.75 0.2">
      <geom type="box" size="0.55 0.45 0.2" mass="2000"/>
    </body>
    <body name="object0" pos="0.025 0.025 0.025">
      <joint name="object0:joint" type="free" damping="0.01"/>
      <geom name="object0" type="box" size="0.025 0.025 0.025" condim="3" mass="2"/>
      <site name="object0" pos="0 0 0" size="0.02"/>
    </body>
  </worldbody>
  <equality>
    <weld body1="robot0:mocap" body2="robot0:gripper_link" solimp="0.9 0.95 0.001" solref="0.02 1"/>
  </equality>
  <contact>
    <exclude body1="robot0:r_gripper_finger_link" body2="robot0:l_gripper_finger_link"/>
  </contact>
  <actuator>
    <position joint="robot0:l_gripper_finger_joint" ctrllimited="true" ctrlrange="0 0.2" kp="30000"/>
    <position joint="robot0:r_gripper_finger_joint" ctrllimited="true" ctrlrange="0 0.2" kp="30000"/>
  </actuator>
</mujoco>
