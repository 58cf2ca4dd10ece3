<?xml version="1.0"?>
<robot name="vfix6">
  <!-- vfix6: the vfix built-in six-axis arm (7 kg payload class, spherical wrist). Mesh-free.
       DH table, inertial parameters, limits and friction are documented in docs/robot.md. -->
  <mujoco>
    <compiler balanceinertia="false" boundmass="0" boundinertia="0" fusestatic="false" discardvisual="true"/>
  </mujoco>
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="-0.02 0 0.11" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="0.482" ixy="0" ixz="0" iyy="0.562" iyz="0" izz="0.802"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><box size="0.42 0.38 0.25"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.05 0.012 0.19" rpy="0 0 0"/>
      <mass value="24"/>
      <inertia ixx="0.490640691" ixy="-0.0017212957" ixz="0.00235684848" iyy="0.547948346" iyz="0.0000707266736" izz="0.519810964"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.36 0.32 0.5"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.015 -0.02 0.32" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.889776564" ixy="0.000474102407" ixz="-0.0241072948" iyy="0.876308842" iyz="0.0157986723" izz="0.0871645937"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <geometry><box size="0.15 0.16 0.9"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.06 0.01 0.12" rpy="0 0 0"/>
      <mass value="9"/>
      <inertia ixx="0.081036294" ixy="-0.00208848119" ixz="-0.00490177369" iyy="0.18292413" iyz="0.000727745324" izz="0.162039576"/>
    </inertial>
    <visual>
      <origin xyz="0.12 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.42 0.17 0.17"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.209 0.004 -0.006" rpy="0 0 0"/>
      <mass value="4.2"/>
      <inertia ixx="0.009275" ixy="0" ixz="0" iyy="0.0547770108" iyz="-0.0000401829502" izz="0.0555779892"/>
    </inertial>
    <visual>
      <origin xyz="0.19 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="0.38"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.035 0 0.004" rpy="0 0 0"/>
      <mass value="2.1"/>
      <inertia ixx="0.0038715116" ixy="-0.0000399822028" ixz="0" iyy="0.0042659884" iyz="0" izz="0.0046375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 -0.012" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000175625" ixy="0" ixz="0" iyy="0.000175625" iyz="0" izz="0.00032"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <link name="ft_sensor">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.000223125" ixy="0" ixz="0" iyy="0.000223125" iyz="0" izz="0.000328125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.045"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <mass value="0.65"/>
      <inertia ixx="0.000677083333" ixy="0" ixz="0" iyy="0.000677083333" iyz="0" izz="0.000270833333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.1"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.9" effort="420"/>
    <dynamics damping="9" friction="10"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.15 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.396263" upper="2.443461" velocity="3.9" effort="560"/>
    <dynamics damping="11" friction="12"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.617994" upper="2.268928" velocity="4.4" effort="280"/>
    <dynamics damping="5.5" friction="7"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.3 0 0.15" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.490659" upper="3.490659" velocity="7" effort="70"/>
    <dynamics damping="1.2" friction="2.5"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.38 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.356194" upper="2.356194" velocity="7" effort="70"/>
    <dynamics damping="1.1" friction="2.2"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.1 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" velocity="10.5" effort="35"/>
    <dynamics damping="0.6" friction="1.4"/>
  </joint>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="link6"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
</robot>
