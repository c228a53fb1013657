<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>anyteleop_core</name>
  <version>0.1.0</version>
  <description>The pure ground of AnyTeleop (no rclpy, no module package): hand conventions, transforms, statistics, the config reader, robot registry and URDF composition, the scene model, bag I/O, process and executable helpers.</description>
  <maintainer email="anyteleop@example.com">AnyTeleop developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- pip: rosbags (bag I/O), pybullet (pybullet_data:// URIs only), example-robot-data -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
