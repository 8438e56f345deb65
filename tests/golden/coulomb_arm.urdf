<?xml version="1.0"?>
<!-- a 2-link arm with viscous and Coulomb joint friction (golden stability reports) -->
<robot name="coulomb_arm">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.15 0 0"/><mass value="0.8"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="30" velocity="5"/><dynamics damping="0.2" friction="0.5"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="15" velocity="5"/><dynamics damping="0.1" friction="0.3"/></joint>
</robot>
