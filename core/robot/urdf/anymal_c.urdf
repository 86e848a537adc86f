<?xml version="1.0" encoding="utf-8"?>
<!-- stride's ANYmal C description, written by tools/urdf/make_anymal_c_urdf.py from the
     public ANYmal C simple description: Copyright 2020 ANYbotics, https://www.anybotics.com,
     BSD 3-Clause License (see NOTICE.md beside this file). Figures are ANYbotics';
     fixed links are lumped, frames re-aligned, geometry reduced to primitives. -->
<robot name="anymal_c">
  <mujoco>
    <compiler inertiafromgeom="false" discardvisual="true" fusestatic="false" angle="radian"/>
  </mujoco>
  <link name="base">
    <inertial>
      <origin xyz="-0.0177939431 -0.000178169613 0.00850433902" rpy="0 0 0"/>
      <mass value="26.37317"/>
      <inertia ixx="0.216711743" ixy="0.00922381131" ixz="0.0589331887" iyy="1.78516169" iyz="-0.000163778017" izz="1.83369945"/>
    </inertial>
    <collision name="base_body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.58 0.14 0.18"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.2175 0.07 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder length="0.145" radius="0.09"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.2175 -0.07 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder length="0.145" radius="0.09"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2175 0.07 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder length="0.145" radius="0.09"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.2175 -0.07 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder length="0.145" radius="0.09"/></geometry>
    </collision>
  </link>
  <joint name="LF_HAA" type="revolute">
    <parent link="base"/>
    <child link="LF_HIP"/>
    <origin xyz="0.2999 0.104 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.72" upper="0.49" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LF_HIP">
    <inertial>
      <origin xyz="0.0566606257 0.0173938871 -0.000460841424" rpy="0 0 0"/>
      <mass value="2.781"/>
      <inertia ixx="0.00329552643" ixy="-4.45346426e-05" ixz="-9.79127299e-05" iyy="0.0049382999" iyz="0.00013580889" izz="0.00583295323"/>
    </inertial>
  </link>
  <joint name="LF_HFE" type="revolute">
    <parent link="LF_HIP"/>
    <child link="LF_THIGH"/>
    <origin xyz="0.0599 0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LF_THIGH">
    <inertial>
      <origin xyz="-4.64995118e-05 0.0308147183 -0.245695734" rpy="0 0 0"/>
      <mass value="3.071"/>
      <inertia ixx="0.0299040493" ixy="-4.42919018e-05" ixz="-9.44799612e-05" iyy="0.0295637935" iyz="0.00414242595" izz="0.00486108453"/>
    </inertial>
    <collision>
      <origin xyz="0 0.05015 -0.1425" rpy="0 0 0"/>
      <geometry><box size="0.075 0.06 0.265"/></geometry>
    </collision>
  </link>
  <joint name="LF_KFE" type="revolute">
    <parent link="LF_THIGH"/>
    <child link="LF_SHANK"/>
    <origin xyz="0 0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LF_SHANK">
    <inertial>
      <origin xyz="0.0612527695 0.00546199925 -0.0806597811" rpy="0 0 0"/>
      <mass value="0.58842"/>
      <inertia ixx="0.00881037982" ixy="5.35713292e-05" ixz="0.00181935369" iyy="0.0101611414" iyz="-2.26604268e-05" izz="0.00154978408"/>
    </inertial>
    <collision>
      <origin xyz="0.0426333184 0.0063259216 -0.152922489" rpy="-0.0398262076 2.86970599 0"/>
      <geometry><cylinder length="0.21776" radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="LF_FOOT_FIXED" type="fixed">
    <parent link="LF_SHANK"/>
    <child link="LF_FOOT"/>
    <origin xyz="0.08795 0.01305 -0.31547" rpy="0 0 0"/>
  </joint>
  <link name="LF_FOOT">
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="RF_HAA" type="revolute">
    <parent link="base"/>
    <child link="RF_HIP"/>
    <origin xyz="0.2999 -0.104 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.49" upper="0.72" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RF_HIP">
    <inertial>
      <origin xyz="0.0567633225 -0.0173938871 -0.000460841424" rpy="0 0 0"/>
      <mass value="2.781"/>
      <inertia ixx="0.00329552643" ixy="-4.50297155e-05" ixz="0.000100004278" iyy="0.0049401209" iyz="-0.00013580889" izz="0.00583477423"/>
    </inertial>
  </link>
  <joint name="RF_HFE" type="revolute">
    <parent link="RF_HIP"/>
    <child link="RF_THIGH"/>
    <origin xyz="0.0599 -0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RF_THIGH">
    <inertial>
      <origin xyz="4.64995114e-05 -0.0308147183 -0.245695734" rpy="0 0 0"/>
      <mass value="3.071"/>
      <inertia ixx="0.0299040493" ixy="-4.43959018e-05" ixz="0.000114793961" iyy="0.0295637935" iyz="-0.00414242595" izz="0.00486108453"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.05015 -0.1425" rpy="0 0 0"/>
      <geometry><box size="0.075 0.06 0.265"/></geometry>
    </collision>
  </link>
  <joint name="RF_KFE" type="revolute">
    <parent link="RF_THIGH"/>
    <child link="RF_SHANK"/>
    <origin xyz="0 -0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RF_SHANK">
    <inertial>
      <origin xyz="0.0612527695 -0.00546199925 -0.0806597811" rpy="0 0 0"/>
      <mass value="0.58842"/>
      <inertia ixx="0.00881037982" ixy="-5.35713292e-05" ixz="0.00181935369" iyy="0.0101611414" iyz="2.26604268e-05" izz="0.00154978408"/>
    </inertial>
    <collision>
      <origin xyz="0.0426333184 -0.0063259216 -0.152922489" rpy="0.0398262076 2.86970599 0"/>
      <geometry><cylinder length="0.21776" radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RF_FOOT_FIXED" type="fixed">
    <parent link="RF_SHANK"/>
    <child link="RF_FOOT"/>
    <origin xyz="0.08795 -0.01305 -0.31547" rpy="0 0 0"/>
  </joint>
  <link name="RF_FOOT">
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="LH_HAA" type="revolute">
    <parent link="base"/>
    <child link="LH_HIP"/>
    <origin xyz="-0.2999 0.104 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.72" upper="0.49" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LH_HIP">
    <inertial>
      <origin xyz="-0.0567633225 0.0173938871 -0.000460841424" rpy="0 0 0"/>
      <mass value="2.781"/>
      <inertia ixx="0.00329552643" ixy="-4.50297155e-05" ixz="-0.000100004278" iyy="0.0049401209" iyz="0.00013580889" izz="0.00583477423"/>
    </inertial>
  </link>
  <joint name="LH_HFE" type="revolute">
    <parent link="LH_HIP"/>
    <child link="LH_THIGH"/>
    <origin xyz="-0.0599 0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LH_THIGH">
    <inertial>
      <origin xyz="-4.64995118e-05 0.0308147183 -0.245695734" rpy="0 0 0"/>
      <mass value="3.071"/>
      <inertia ixx="0.0299040493" ixy="-4.43959018e-05" ixz="-0.000114793961" iyy="0.0295637935" iyz="0.00414242595" izz="0.00486108453"/>
    </inertial>
    <collision>
      <origin xyz="0 0.05015 -0.1425" rpy="0 0 0"/>
      <geometry><box size="0.075 0.06 0.265"/></geometry>
    </collision>
  </link>
  <joint name="LH_KFE" type="revolute">
    <parent link="LH_THIGH"/>
    <child link="LH_SHANK"/>
    <origin xyz="0 0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="LH_SHANK">
    <inertial>
      <origin xyz="-0.0612527695 0.00546199925 -0.0806597811" rpy="0 0 0"/>
      <mass value="0.58842"/>
      <inertia ixx="0.00881037982" ixy="-5.35713292e-05" ixz="-0.00181935369" iyy="0.0101611414" iyz="-2.26604268e-05" izz="0.00154978408"/>
    </inertial>
    <collision>
      <origin xyz="-0.0426333184 0.0063259216 -0.152922489" rpy="-0.0398262076 -2.86970599 0"/>
      <geometry><cylinder length="0.21776" radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="LH_FOOT_FIXED" type="fixed">
    <parent link="LH_SHANK"/>
    <child link="LH_FOOT"/>
    <origin xyz="-0.08795 0.01305 -0.31547" rpy="0 0 0"/>
  </joint>
  <link name="LH_FOOT">
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="RH_HAA" type="revolute">
    <parent link="base"/>
    <child link="RH_HIP"/>
    <origin xyz="-0.2999 -0.104 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.49" upper="0.72" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RH_HIP">
    <inertial>
      <origin xyz="-0.0566606257 -0.0173938871 -0.000460841424" rpy="0 0 0"/>
      <mass value="2.781"/>
      <inertia ixx="0.00329552643" ixy="-4.45346426e-05" ixz="9.79127299e-05" iyy="0.0049382999" iyz="-0.00013580889" izz="0.00583295323"/>
    </inertial>
  </link>
  <joint name="RH_HFE" type="revolute">
    <parent link="RH_HIP"/>
    <child link="RH_THIGH"/>
    <origin xyz="-0.0599 -0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RH_THIGH">
    <inertial>
      <origin xyz="4.64995114e-05 -0.0308147183 -0.245695734" rpy="0 0 0"/>
      <mass value="3.071"/>
      <inertia ixx="0.0299040493" ixy="-4.42919018e-05" ixz="9.44799611e-05" iyy="0.0295637935" iyz="-0.00414242595" izz="0.00486108453"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.05015 -0.1425" rpy="0 0 0"/>
      <geometry><box size="0.075 0.06 0.265"/></geometry>
    </collision>
  </link>
  <joint name="RH_KFE" type="revolute">
    <parent link="RH_THIGH"/>
    <child link="RH_SHANK"/>
    <origin xyz="0 -0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-9.42477796" upper="9.42477796" effort="80" velocity="7.5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="RH_SHANK">
    <inertial>
      <origin xyz="-0.0612527695 -0.00546199925 -0.0806597811" rpy="0 0 0"/>
      <mass value="0.58842"/>
      <inertia ixx="0.00881037982" ixy="5.35713292e-05" ixz="-0.00181935369" iyy="0.0101611414" iyz="2.26604268e-05" izz="0.00154978408"/>
    </inertial>
    <collision>
      <origin xyz="-0.0426333184 -0.0063259216 -0.152922489" rpy="0.0398262076 -2.86970599 0"/>
      <geometry><cylinder length="0.21776" radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="RH_FOOT_FIXED" type="fixed">
    <parent link="RH_SHANK"/>
    <child link="RH_FOOT"/>
    <origin xyz="-0.08795 -0.01305 -0.31547" rpy="0 0 0"/>
  </joint>
  <link name="RH_FOOT">
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
</robot>
