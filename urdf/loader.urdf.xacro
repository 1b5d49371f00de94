<?xml version="1.0"?>
<!--
  The wheel loader's front end as a robot: expands the macro of one
  description, urdf/<mechanism>.urdf.xacro (written by the
  wheel-loader-kinematics urdf command with its xacro option).

    xacro loader.urdf.xacro mechanism:=loader_5t > loader_5t.urdf

  To put the front end on a robot of your own, include the description's
  file and call the macro with a prefix and the parent link:

    <xacro:include filename="$(find wheel_loader_kinematics)/urdf/loader_5t.urdf.xacro"/>
    <xacro:wheel_loader_front_end prefix="loader_" parent="chassis" xyz="1.2 0 0"/>
-->
<robot name="$(arg mechanism)" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="mechanism" default="li2015"/>
  <xacro:include filename="$(arg mechanism).urdf.xacro"/>
  <xacro:wheel_loader_front_end/>
</robot>
