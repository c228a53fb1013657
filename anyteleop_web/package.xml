<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>anyteleop_web</name>
  <version>0.1.0</version>
  <description>meshcat web viewer and status page for remote and collaborative teleoperation.</description>
  <maintainer email="anyteleop@example.com">AnyTeleop developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>anyteleop_msgs</exec_depend>
  <exec_depend>anyteleop_core</exec_depend>
  <exec_depend>anyteleop_ros</exec_depend>
  <exec_depend>anyteleop_detection</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
