<?xml version="1.0"?>
<!--
  Aerobot-like wheel-legged humanoid, planar (sagittal) stand-in model.

  The published Aerobot papers give no masses or lengths: every number below is this project's
  own Aerobot-like choice (see README.md, "The model"). Total mass 46.8 kg.

  Conventions: x forward, z up, every actuated joint rotates about +y (a positive angle tilts +z
  toward +x). Zero configuration: every link straight up, arms hanging straight down.
  The root link (shank) is attached to the world by a planar floating base (x, z, pitch) that the
  model adds; it is the shank frame at the drive-wheel axle. Lateral (y) offsets are kept for
  visualisation only: the sagittal model projects them away. Both drive wheels are lumped into one.
  Contacts: drive_wheel and castor touch the ground z = 0 with their collision cylinders
  (radius 0.10 and 0.04).
-->
<robot name="aerobot">
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="body"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="accent"><color rgba="0.9 0.45 0.1 1"/></material>

  <link name="shank">
    <inertial>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.116" ixy="0" ixz="0" iyy="0.116" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><box size="0.08 0.30 0.40"/></geometry>
      <material name="body"/>
    </visual>
  </link>

  <link name="drive_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.008"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.10" length="0.36"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.10" length="0.36"/></geometry>
    </collision>
  </link>
  <joint name="wheel_joint" type="continuous">
    <parent link="shank"/>
    <child link="drive_wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="60" velocity="15"/>
  </joint>

  <link name="stabiliser">
    <inertial>
      <origin xyz="-0.15 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.021" iyz="0" izz="0.021"/>
    </inertial>
    <visual>
      <origin xyz="-0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.04 0.03"/></geometry>
      <material name="accent"/>
    </visual>
  </link>
  <joint name="stabiliser_joint" type="revolute">
    <parent link="shank"/>
    <child link="stabiliser"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="0.5" effort="150" velocity="2.0"/>
  </joint>

  <link name="castor">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.00024" iyz="0" izz="0.00012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="castor_mount" type="fixed">
    <parent link="stabiliser"/>
    <child link="castor"/>
    <origin xyz="-0.35 0 0" rpy="0 0 0"/>
  </joint>

  <link name="thigh">
    <inertial>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.085" ixy="0" ixz="0" iyy="0.085" iyz="0" izz="0.012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><box size="0.08 0.26 0.40"/></geometry>
      <material name="body"/>
    </visual>
  </link>
  <joint name="thigh_joint" type="revolute">
    <parent link="shank"/>
    <child link="thigh"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.3" upper="0.3" effort="250" velocity="3.5"/>
  </joint>

  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.22" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.60" ixy="0" ixz="0" iyy="0.567" iyz="0" izz="0.25"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><box size="0.20 0.36 0.52"/></geometry>
      <material name="body"/>
    </visual>
  </link>
  <joint name="torso_joint" type="revolute">
    <parent link="thigh"/>
    <child link="torso"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="2.3" effort="150" velocity="3.0"/>
  </joint>

  <link name="head">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.014" ixy="0" ixz="0" iyy="0.014" iyz="0" izz="0.014"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.11"/></geometry>
      <material name="accent"/>
    </visual>
  </link>
  <joint name="neck" type="fixed">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="0 0 0.62" rpy="0 0 0"/>
  </joint>

  <link name="left_arm">
    <inertial>
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.064" ixy="0" ixz="0" iyy="0.064" iyz="0" izz="0.003"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.55"/></geometry>
      <material name="body"/>
    </visual>
  </link>
  <joint name="left_shoulder_joint" type="revolute">
    <parent link="torso"/>
    <child link="left_arm"/>
    <origin xyz="0 0.22 0.50" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="30" velocity="4.0"/>
  </joint>

  <link name="right_arm">
    <inertial>
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.064" ixy="0" ixz="0" iyy="0.064" iyz="0" izz="0.003"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.55"/></geometry>
      <material name="body"/>
    </visual>
  </link>
  <joint name="right_shoulder_joint" type="revolute">
    <parent link="torso"/>
    <child link="right_arm"/>
    <origin xyz="0 -0.22 0.50" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="30" velocity="4.0"/>
  </joint>
</robot>
