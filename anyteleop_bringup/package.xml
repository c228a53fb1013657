<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>anyteleop_bringup</name>
  <version>0.1.0</version>
  <description>Bringup: the anyteleop launcher and ROS launch file, graphs, the recorder and monitor nodes, demo export and replay. Depended on by nothing.</description>
  <maintainer email="anyteleop@example.com">AnyTeleop developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>anyteleop_core</exec_depend>
  <exec_depend>anyteleop_ros</exec_depend>
  <exec_depend>anyteleop_retargeting</exec_depend>
  <exec_depend>anyteleop_motion</exec_depend>
  <exec_depend>anyteleop_detection</exec_depend>
  <exec_depend>anyteleop_fusion</exec_depend>
  <exec_depend>anyteleop_sim_bridge</exec_depend>
  <exec_depend>anyteleop_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
