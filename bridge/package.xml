<?xml version="1.0"?>
<!-- Makes this directory the ROS package "agrinav" so that roslaunch can find the agrinav binary
     (copy or link target/release/agrinav here) and launch/agrinav.launch. -->
<package format="2">
  <name>agrinav</name>
  <version>0.1.0</version>
  <description>agrinav: navigation and obstacle avoidance for agricultural robots (Han et al. 2023) as a ROS 1 node</description>
  <maintainer email="maintainers@example.invalid">agrinav maintainers</maintainer>
  <license>MIT OR Apache-2.0</license>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
</package>
