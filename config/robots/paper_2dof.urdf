<?xml version="1.0"?>
<!-- The paper's planar two-link arm (Darajat et al. 2026, Table 1) for pinocchio, written for ftc_arm_ros.
     Uniform rods: m1 = 1.0 kg, l1 = 0.5 m; m2 = 0.8 kg, l2 = 0.4 m; g = 9.81 (pinocchio's default gravity, -z).
     Links lie along x and turn about -y, so q is measured from the horizontal and a positive q lifts the
     link (z = l sin q): M, C qdot and G equal ftc_arm_ros.core.arms.AnalyticArm(ArmParams()) (coriolis
     "consistent"; test/test_urdf.py checks it). Each rod has its centre of mass at l/2 and m l^2 / 12 about the
     two transverse axes (y, z); ixx, about the rod's own axis, is 0: a planar arm turning about y never
     spins a link about x (test/test_urdf.py shows M does not depend on it). The paper gives no joint limits:
     position +-pi, effort 1000 N m (the plant's max_command), velocity 100 rad/s are placeholders. -->
<robot name="paper_2dof">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.01066666666666667" iyz="0" izz="0.01066666666666667"/>
    </inertial>
  </link>
</robot>
