<?xml version="1.0"?>
<!-- PUMA 560, joints 1-3 and the wrist as a point mass: data/puma560.yaml (Cheng 2011 Tables 2-4,
     from Armstrong, Khatib & Burdick 1986) written as a URDF by gravbal. The YAML file documents
     how the tables are read; this file holds the same numbers:

     joints   Craig's modified D-H placement Rx(alpha_{i-1}) Tx(a_{i-1}) Tz(d_i) of joint i in
              frame i-1 is the URDF origin rpy = (alpha_{i-1}, 0, 0),
              xyz = (a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i); each joint turns
              about its own z (q = 0: upper arm horizontal, forearm pointing up).
     links    mass and inertia (Tables 3-4) about the centre of mass, axes of the joint's frame;
              the centre r - (0, 0, d_i) (Table 4's r_z is measured from the common normal).
     wrist    links 4-6 (1.25 kg) as a point mass at Table 4's wrist r - (0, 0, d_4) in the
              frame of the wrist centre (frame 4 of Table 2, theta_4 = 0), a fixed link.
     limits   effort = Table 4's torque limits (N m). The thesis gives no joint speeds:
              velocity="0" (the URDF needs the attribute; gravbal reads 0 as no limit).
     base     z up (REP 103); gravity -z (gravbal's default for URDF arms).
     Options (end point, balanced joints, Tables 5-6 sizes, analysis region):
     puma560.gravbal.yaml beside this file. -->
<robot name="puma560">
  <link name="base_link"/>

  <joint name="joint_1" type="continuous">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="97.6" velocity="0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.35"/>
    </inertial>
  </link>

  <!-- alpha_1 = -90 deg, a_1 = 0, d_2 = 0.2435 -->
  <joint name="joint_2" type="continuous">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0.2435 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="186.4" velocity="0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <!-- r = (0.068, 0.006, 0.2275), d_2 = 0.2435 -->
      <origin xyz="0.068 0.006 -0.016" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>

  <!-- alpha_2 = 0, a_2 = 0.4318, d_3 = -0.0934 -->
  <joint name="joint_3" type="continuous">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.4318 0 -0.0934" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="89.4" velocity="0"/>
  </joint>
  <link name="link_3">
    <inertial>
      <!-- r = (0, -0.070, -0.0794), d_3 = -0.0934 -->
      <origin xyz="0 -0.070 0.014" rpy="0 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.0125" iyz="0" izz="0.086"/>
    </inertial>
  </link>

  <!-- the wrist centre: alpha_3 = +90 deg, a_3 = -0.0203, d_4 = 0.4331 -->
  <joint name="wrist_centre_joint" type="fixed">
    <parent link="link_3"/>
    <child link="wrist_centre"/>
    <origin xyz="-0.0203 -0.4331 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="wrist_centre">
    <inertial>
      <!-- the wrist, r = (0, -0.0203, 0.4141) in this frame, d_4 = 0.4331 -->
      <origin xyz="0 -0.0203 -0.019" rpy="0 0 0"/>
      <mass value="1.25"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
