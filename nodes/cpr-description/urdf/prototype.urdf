<?xml version="1.0"?>
<!--
  The 3-PUU chest-compression robot of Li and Xu, generated from the model parameters by the
  cpr-description binary (nodes/cpr-description): do not edit, regenerate.

  Parameters (SI units): a = 0.15 m, b = 0.02 m, l = 0.18 m, alpha = 0.7853981633974483 rad,
  twist = 0 rad, S = 0.05 m, phi = 0.3839724354387525 rad; m_p = 0.4 kg, m_s = 0.4 kg,
  m_l = 0.2 kg, p = 0.003 m per revolution.

  A CLOSED CHAIN AS AN OPEN TREE. The robot is a parallel manipulator: base, three
  prismatic-universal-universal limbs and the platform form three kinematic loops, which URDF
  cannot express. This file is a tree that is honest about it:
    cpr_base -> rail_i (fixed) -> nut_i (prismatic, the actuated joint) -> leg_i_cross and
    leg_i (the nut's U joint as two revolute joints) for each limb i, and
    cpr_base -> platform_slide_x -> platform_slide_y -> platform (three prismatic joints
    platform_x, platform_y, platform_z: the platform of this translational manipulator only
    translates).
  The loops are closed by the values, not by the file: the legs end at the platform joints
  B_i = p + b_i only for the joint values the model computes (forward kinematics of the screw
  angles; nodes/cpr-description, LinkPoses). Moving one joint alone (e.g. with a joint state
  publisher GUI) breaks the chain. The platform U joints are not joints of this tree: the
  platform only translates, so their angles equal those of the nut U joints.

  Joints and their values:
    nut_i_displacement  d_i (m) along the rail, |d_i| <= S; the motor's screw angle is
                        screw_i = 2 pi d_i / p (eq 2 of the paper).
    leg_i_u1, leg_i_u2  the U-joint angles psi_1 (about the first axis, fixed to the nut) and
                        psi_2 (about the second axis, across the leg) as defined in
                        nodes/cpr-model/src/limits.rs; |psi| <= phi; zero at home.
    platform_x/y/z      p - p_home (m); the limits bound the reachable workspace.
  All joints are zero at home (nuts at mid stroke, p_home = (0, 0, -0.12449899597988731) m).
  effort and velocity are 0: the drive's limits are node parameters, not model parameters.

  Masses (Table II of the paper): each nut carries m_s, each leg m_l (a uniform rod), the
  platform m_p (disc and compression pad). The paper's dynamics lump each leg's mass half on
  its nut and half on the platform: m_s + m_l/2 per nut and m_p + 3 m_l/2 for the platform
  (Section V-A1); it neglects the legs' rotational inertia. The masses here add up to the same
  total. Shapes are display geometry sized from S; the paper gives no shapes.
-->
<robot name="cpr_3puu">
  <material name="aluminium"><color rgba="0.78 0.8 0.83 1"/></material>
  <material name="steel"><color rgba="0.35 0.37 0.4 1"/></material>
  <material name="brass"><color rgba="0.85 0.62 0.22 1"/></material>
  <material name="anodised_blue"><color rgba="0.18 0.38 0.78 1"/></material>
  <material name="black"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="pad_red"><color rgba="0.8 0.16 0.14 1"/></material>
  <!-- The base: a plate above the rails (fixed to the world). -->
  <link name="cpr_base">
    <visual>
      <origin xyz="0 0 0.075407" rpy="0 0 0"/>
      <geometry><cylinder radius="0.220558" length="0.01"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.075407" rpy="0 0 0"/>
      <geometry><cylinder radius="0.220558" length="0.01"/></geometry>
    </collision>
  </link>
  <!-- Limb 1 at azimuth 0 deg. -->
  <link name="rail_1">
    <visual>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
    </collision>
  </link>
  <joint name="rail_1_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_1"/>
    <origin xyz="0.15 0 0" rpy="0 -0.7853981633974483 0"/>
  </joint>
  <link name="nut_1">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00004166666666666668" ixy="0" ixz="0" iyy="0.00005083333333333334" iyz="0" izz="0.00005083333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
    </collision>
  </link>
  <joint name="nut_1_displacement" type="prismatic">
    <parent link="rail_1"/>
    <child link="nut_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_1_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="leg_1_u1" type="revolute">
    <parent link="nut_1"/>
    <child link="leg_1_cross"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- The leg: x from C_i to B_i (length l), the second U-joint pin along z. -->
  <link name="leg_1">
    <inertial>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000016000000000000001" ixy="0" ixz="0" iyy="0.0005408" iyz="0" izz="0.0005408"/>
    </inertial>
    <visual>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="leg_1_u2" type="revolute">
    <parent link="leg_1_cross"/>
    <child link="leg_1"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.021611666999616943 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- Limb 2 at azimuth 120 deg. -->
  <link name="rail_2">
    <visual>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
    </collision>
  </link>
  <joint name="rail_2_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_2"/>
    <origin xyz="-0.07499999999999997 0.1299038105676658 0" rpy="0 -0.7853981633974483 2.0943951023931953"/>
  </joint>
  <link name="nut_2">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00004166666666666668" ixy="0" ixz="0" iyy="0.00005083333333333334" iyz="0" izz="0.00005083333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
    </collision>
  </link>
  <joint name="nut_2_displacement" type="prismatic">
    <parent link="rail_2"/>
    <child link="nut_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_2_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="leg_2_u1" type="revolute">
    <parent link="nut_2"/>
    <child link="leg_2_cross"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- The leg: x from C_i to B_i (length l), the second U-joint pin along z. -->
  <link name="leg_2">
    <inertial>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000016000000000000001" ixy="0" ixz="0" iyy="0.0005408" iyz="0" izz="0.0005408"/>
    </inertial>
    <visual>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="leg_2_u2" type="revolute">
    <parent link="leg_2_cross"/>
    <child link="leg_2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.02161166699961694 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- Limb 3 at azimuth 240 deg. -->
  <link name="rail_3">
    <visual>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.006786 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.143571 0.012 0.012"/></geometry>
    </collision>
  </link>
  <joint name="rail_3_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_3"/>
    <origin xyz="-0.07500000000000007 -0.12990381056766576 0" rpy="0 -0.7853981633974483 4.1887902047863905"/>
  </joint>
  <link name="nut_3">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00004166666666666668" ixy="0" ixz="0" iyy="0.00005083333333333334" iyz="0" izz="0.00005083333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.03 0.025 0.025"/></geometry>
    </collision>
  </link>
  <joint name="nut_3_displacement" type="prismatic">
    <parent link="rail_3"/>
    <child link="nut_3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_3_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
  </link>
  <joint name="leg_3_u1" type="revolute">
    <parent link="nut_3"/>
    <child link="leg_3_cross"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- The leg: x from C_i to B_i (length l), the second U-joint pin along z. -->
  <link name="leg_3">
    <inertial>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000016000000000000001" ixy="0" ixz="0" iyy="0.0005408" iyz="0" izz="0.0005408"/>
    </inertial>
    <visual>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0025" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.09 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="leg_3_u2" type="revolute">
    <parent link="leg_3_cross"/>
    <child link="leg_3"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.021611666999616613 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- The platform: three massless slides, then the platform at P. -->
  <link name="platform_slide_x"/>
  <joint name="platform_x" type="prismatic">
    <parent link="cpr_base"/>
    <child link="platform_slide_x"/>
    <origin xyz="0 0 -0.12449899597988731" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.07327347223011867" upper="0.08060081945313052" effort="0" velocity="0"/>
  </joint>
  <link name="platform_slide_y"/>
  <joint name="platform_y" type="prismatic">
    <parent link="platform_slide_x"/>
    <child link="platform_slide_y"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.07327347223011867" upper="0.07327347223011865" effort="0" velocity="0"/>
  </joint>
  <!-- Origin P; the pad hangs below the disc; the balls are the U joints B_i. -->
  <link name="platform">
    <inertial>
      <origin xyz="0 0 -0.006918819188191884" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00008944591860586503" ixy="0" ixz="0" iyy="0.00008944591860586503" iyz="0" izz="0.00013672047970479708"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0275" length="0.01"/></geometry>
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.015"/></geometry>
      <material name="pad_red"/>
    </visual>
    <visual>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.009999999999999995 0.017320508075688773 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.010000000000000009 -0.01732050807568877 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0275" length="0.01"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.015"/></geometry>
    </collision>
  </link>
  <joint name="platform_z" type="prismatic">
    <parent link="platform_slide_y"/>
    <child link="platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.06594612500710681" upper="0.09525551389915426" effort="0" velocity="0"/>
  </joint>
</robot>
