<?xml version="1.0"?>
<!--
  paper_2link.urdf - the planar 2-link arm of the paper's Section 5, as a URDF
  whose Pinocchio dynamics equal the paper's closed form exactly.

  Closed form (entry (2,1) of M0 corrected to m1 + m2 cos q2; the paper prints
  m1 + q02 cos q2, which is not symmetric):
    M0 = [[J + m1 + 2 m2 cos q2, m1 + m2 cos q2], [m1 + m2 cos q2, m1]]
    C0 = [[-m2 dq2 sin q2, -m2 (dq1 + dq2) sin q2], [m2 dq1 sin q2, 0]]
    G0 = [m3 g cos q1 + m4 g cos(q1 + q2), m4 g cos(q1 + q2)]
    J = 13.33, m1 = 8.98, m2 = 8.75, m3 = 15, m4 = 8.75, g = 9.8
  g = 9.8 is NOT Pinocchio's default (9.81): set model.gravity.linear to
  (0, 0, -9.8) to reproduce the paper.

  Geometry. q1 is measured from the horizontal (G0 has cos q1), so the arm
  moves in the vertical x-z plane: both joint axes are (0, -1, 0) and both
  links point along +x at q = 0, so q = 0 is horizontal along +x and positive
  q1 raises the arm. Gravity is along -z. The base is fixed.

  Identification. For a planar 2R arm with link masses ma, mb, centre-of-mass
  distances lc1, lc2 from their joints, link-1 length l1 and centroidal
  inertias Ia, Ib about the joint-axis direction, the standard Lagrangian
  model has exactly the closed form above with
    m1 = Ib + mb lc2^2                 = 8.98
    m2 = mb l1 lc2                     = 8.75
    J  = Ia + ma lc1^2 + mb l1^2       = 13.33
    m3 = ma lc1 + mb l1                = 15
    m4 = mb lc2                        = 8.75
  m2 = m4 forces l1 = 1. The remaining freedom is (lc1, lc2); we choose
    lc2 = 0.875 -> mb = 8.75 / 0.875 = 10,  Ib = 8.98 - 10 * 0.875^2 = 1.32375
    lc1 = 0.5   -> ma = (15 - 10) / 0.5 = 10, Ia = 13.33 - 10 - 10 * 0.5^2 = 0.83
  (round masses, and link 1's centre of mass in the middle of the link).
  The out-of-plane inertias do not enter M, C, G; they are chosen as those of
  a solid cylinder along x (axial moment m r^2 / 2, transverse moments equal):
    link 1: r = 0.05 -> Ixx = 0.0125, Iyy = Izz = 0.83
            (equivalent uniform cylinder 0.994 m long, x in [0.003, 0.997])
    link 2: r = 0.10 -> Ixx = 0.05,   Iyy = Izz = 1.32375
            (equivalent uniform cylinder 1.248 m long, x in [0.251, 1.499])
  Both are positive definite and satisfy the triangle inequality. The tip
  frame tool0 sits at l2 = 1.5, where link 2's equivalent cylinder ends.

  Why l2 = 1.5 and not 1.0: the paper's numbers put link 2's centre of mass
  at lc2 = 0.875 with a centroidal radius of gyration sqrt(Ib / mb) = 0.364 m.
  A uniform rod spanning [0, 1.0] cannot have that (its centre of mass would
  be at 0.5). More generally, no choice of (lc1, lc2) makes both links uniform
  rods that span joint-to-joint: that needs mb <= 9.99 for link 1 and
  mb >= 11.37 for link 2. So link 2 carries its mass outboard (a light
  connector from the elbow to x = 0.25, then the heavy part). The connector
  is drawn (visual + collision) but its mass is lumped into the cylinder.

  Limits (not in the paper): position +-pi, so every configuration of the
  vertical plane is inside the limits; velocity 10 rad/s, well above the
  leader trajectory's peak of 0.1 pi = 0.31 rad/s; effort 2000 N m, about
  8x the largest static gravity torque ((m3 + m4) g = 232.75 N m at joint 1),
  leaving room for transient control effort. The paper imposes no torque
  bound.
-->
<robot name="paper_2link">
  <material name="base_grey">
    <color rgba="0.3 0.3 0.3 1.0"/>
  </material>
  <material name="link1_orange">
    <color rgba="0.95 0.5 0.1 1.0"/>
  </material>
  <material name="link2_blue">
    <color rgba="0.15 0.4 0.85 1.0"/>
  </material>
  <material name="joint_black">
    <color rgba="0.1 0.1 0.1 1.0"/>
  </material>

  <!-- Fixed base: a motor housing around joint 1's axis, set back in +y so
       the links (in the plane y = 0) never touch it. Massless for dynamics:
       the base is welded to the world. -->
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.1 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.12" length="0.1"/>
      </geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.1 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.12" length="0.1"/>
      </geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="2000.0" velocity="10.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0125" ixy="0.0" ixz="0.0" iyy="0.83" iyz="0.0" izz="0.83"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.05" length="1.0"/>
      </geometry>
      <material name="link1_orange"/>
    </visual>
    <!-- elbow motor housing (visual only) -->
    <visual>
      <origin xyz="1.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.08" length="0.14"/>
      </geometry>
      <material name="joint_black"/>
    </visual>
    <collision>
      <origin xyz="0.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.05" length="1.0"/>
      </geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="2000.0" velocity="10.0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.875 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="0.05" ixy="0.0" ixz="0.0" iyy="1.32375" iyz="0.0" izz="1.32375"/>
    </inertial>
    <!-- light connector from the elbow to x = 0.25 -->
    <visual>
      <origin xyz="0.125 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.25"/>
      </geometry>
      <material name="link2_blue"/>
    </visual>
    <!-- heavy outboard part, x in [0.25, 1.5] -->
    <visual>
      <origin xyz="0.875 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.1" length="1.25"/>
      </geometry>
      <material name="link2_blue"/>
    </visual>
    <collision>
      <origin xyz="0.125 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.25"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.875 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.1" length="1.25"/>
      </geometry>
    </collision>
  </link>

  <joint name="tool0_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool0"/>
    <origin xyz="1.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>

  <!-- tip frame, massless -->
  <link name="tool0"/>
</robot>
