<?xml version="1.0"?>
<!--
  The 3-PUU chest-compression robot of Li and Xu, generated from the model parameters by the
  cpr-description binary (nodes/cpr-description): do not edit, regenerate.

  Parameters (SI units): a = 0.2706 m, b = 0.029 m, l = 0.2895 m, alpha = 0.5967280712568612 rad,
  twist = 0 rad, S = 0.0579 m, phi = 0.3839724354387525 rad; m_p = 0.4 kg, m_s = 0.4 kg,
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
  All joints are zero at home (nuts at mid stroke, p_home = (0, 0, -0.15949824450444589) m).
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
      <origin xyz="0 0 0.080219" rpy="0 0 0"/>
      <geometry><cylinder radius="0.36792" length="0.01158"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.080219" rpy="0 0 0"/>
      <geometry><cylinder radius="0.36792" length="0.01158"/></geometry>
    </collision>
  </link>
  <!-- Limb 1 at azimuth 0 deg. -->
  <link name="rail_1">
    <visual>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
    </collision>
  </link>
  <joint name="rail_1_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_1"/>
    <origin xyz="0.2706 0 0" rpy="0 -0.5967280712568612 0"/>
  </joint>
  <link name="nut_1">
    <inertial>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0000558735" ixy="0" ixz="0" iyy="0.00006816566999999999" iyz="0" izz="0.00006816566999999999"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
    </collision>
  </link>
  <joint name="nut_1_displacement" type="prismatic">
    <parent link="rail_1"/>
    <child link="nut_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0579" upper="0.0579" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_1_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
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
      <origin xyz="0.14475 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000021455423999999997" ixy="0" ixz="0" iyy="0.0013979102711999998" iyz="0" izz="0.0013979102711999998"/>
    </inertial>
    <visual>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
    </collision>
  </link>
  <joint name="leg_1_u2" type="revolute">
    <parent link="leg_1_cross"/>
    <child link="leg_1"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.013233276142545014 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- Limb 2 at azimuth 120 deg. -->
  <link name="rail_2">
    <visual>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
    </collision>
  </link>
  <joint name="rail_2_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_2"/>
    <origin xyz="-0.13529999999999995 0.23434647426406913 0" rpy="0 -0.5967280712568612 2.0943951023931953"/>
  </joint>
  <link name="nut_2">
    <inertial>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0000558735" ixy="0" ixz="0" iyy="0.00006816566999999999" iyz="0" izz="0.00006816566999999999"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
    </collision>
  </link>
  <joint name="nut_2_displacement" type="prismatic">
    <parent link="rail_2"/>
    <child link="nut_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0579" upper="0.0579" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_2_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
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
      <origin xyz="0.14475 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000021455423999999997" ixy="0" ixz="0" iyy="0.0013979102711999998" iyz="0" izz="0.0013979102711999998"/>
    </inertial>
    <visual>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
    </collision>
  </link>
  <joint name="leg_2_u2" type="revolute">
    <parent link="leg_2_cross"/>
    <child link="leg_2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.013233276142544902 -3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- Limb 3 at azimuth 240 deg. -->
  <link name="rail_3">
    <visual>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <origin xyz="0.010692 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.171923 0.013896 0.013896"/></geometry>
    </collision>
  </link>
  <joint name="rail_3_mount" type="fixed">
    <parent link="cpr_base"/>
    <child link="rail_3"/>
    <origin xyz="-0.13530000000000011 -0.23434647426406904 0" rpy="0 -0.5967280712568612 4.1887902047863905"/>
  </joint>
  <link name="nut_3">
    <inertial>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0000558735" ixy="0" ixz="0" iyy="0.00006816566999999999" iyz="0" izz="0.00006816566999999999"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
      <material name="brass"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01737" rpy="0 0 0"/>
      <geometry><box size="0.03474 0.02895 0.02895"/></geometry>
    </collision>
  </link>
  <joint name="nut_3_displacement" type="prismatic">
    <parent link="rail_3"/>
    <child link="nut_3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.0579" upper="0.0579" effort="0" velocity="0"/>
  </joint>
  <!-- The U-joint cross: massless, its pin along the first axis (z). -->
  <link name="leg_3_cross">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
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
      <origin xyz="0.14475 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000021455423999999997" ixy="0" ixz="0" iyy="0.0013979102711999998" iyz="0" izz="0.0013979102711999998"/>
    </inertial>
    <visual>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
      <material name="anodised_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002895" length="0.04632"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0.14475 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.004632" length="0.2895"/></geometry>
    </collision>
  </link>
  <joint name="leg_3_u2" type="revolute">
    <parent link="leg_3_cross"/>
    <child link="leg_3"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 -0.013233276142545125 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3839724354387525" upper="0.3839724354387525" effort="0" velocity="0"/>
  </joint>
  <!-- The platform: three massless slides, then the platform at P. -->
  <link name="platform_slide_x"/>
  <joint name="platform_x" type="prismatic">
    <parent link="cpr_base"/>
    <child link="platform_slide_x"/>
    <origin xyz="0 0 -0.15949824450444589" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.09593085105309676" upper="0.09593085105309679" effort="0" velocity="0"/>
  </joint>
  <link name="platform_slide_y"/>
  <joint name="platform_y" type="prismatic">
    <parent link="platform_slide_x"/>
    <child link="platform_slide_y"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.08527186760275268" upper="0.08527186760275268" effort="0" velocity="0"/>
  </joint>
  <!-- Origin P; the pad hangs below the disc; the balls are the U joints B_i. -->
  <link name="platform">
    <inertial>
      <origin xyz="0 0 -0.006796852180216249" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00014265334204976163" ixy="0" ixz="0" iyy="0.00014265334204976163" iyz="0" izz="0.00022936996561726043"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.037685" length="0.01158"/></geometry>
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.014475" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02895" length="0.01737"/></geometry>
      <material name="pad_red"/>
    </visual>
    <visual>
      <origin xyz="0.029 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.00579"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.014499999999999994 0.025114736709748724 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.00579"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.014500000000000013 -0.025114736709748713 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.00579"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.037685" length="0.01158"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.014475" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02895" length="0.01737"/></geometry>
    </collision>
  </link>
  <joint name="platform_z" type="prismatic">
    <parent link="platform_slide_y"/>
    <child link="platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.09161541423688124" upper="0.1312523861747864" effort="0" velocity="0"/>
  </joint>
</robot>
