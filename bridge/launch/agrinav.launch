<!-- agrinav as the local planner of a ROS 1 robot: rplidar_ros /scan + a camera in, /cmd_vel out.
     The binary is found as package "agrinav" (bridge/package.xml; put `agrinav` in that directory
     or on ROS_PACKAGE_PATH's agrinav package), or set `bin` to its absolute path.
     roslaunch agrinav agrinav.launch config:=/path/controller.toml compressed:=true
     Private parameters (<param> inside the node, or rosparam set /agrinav/...) win over these
     arguments and the config file: ~scan_topic, ~image_topic, ~compressed, ~odom_topic,
     ~camera_info_topic, ~cmd_vel_topic, ~obstacles_topic, ~status_topic, ~mask_topic,
     ~base_frame, ~lidar_pose, ~scan_stale_ms, ~input_stale_ms, ~config, and controller keys as
     ~controller/<section>/<key>, e.g. <param name="controller/control/max_speed_mps" value="0.5"/> -->
<launch>
  <arg name="config" default="" doc="controller TOML (empty: the paper's defaults)"/>
  <arg name="scan" default="/scan"/>
  <arg name="image" default="/image_raw" doc="raw Image topic, or the CompressedImage topic with compressed:=true"/>
  <arg name="compressed" default="false"/>
  <arg name="odom" default="/odom"/>
  <arg name="camera_info" default="/camera_info"/>
  <arg name="cmd_vel" default="/cmd_vel"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="lidar_pose" default="" doc="x_m,y_m,yaw_rad of the LiDAR on the robot (empty: the config's calibrated [lidar] pose)"/>
  <arg name="scan_stale_ms" default="500"/>

  <node name="agrinav" pkg="agrinav" type="agrinav" output="screen" required="true"
        args="ros --config=$(arg config)
              --scan-topic $(arg scan) --image-topic $(arg image) --compressed $(arg compressed)
              --odom-topic $(arg odom) --camera-info-topic $(arg camera_info) --cmd-vel-topic $(arg cmd_vel)
              --base-frame $(arg base_frame) --lidar-pose=$(arg lidar_pose) --scan-stale-ms $(arg scan_stale_ms)"/>
</launch>
