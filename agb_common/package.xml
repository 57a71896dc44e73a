<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>agb_common</name>
  <version>0.1.0</version>
  <description>Shared core of the agb packages: parameter files (YAML with provenance, overrides, per-package config folders), exact discretisation, and the ROS 2 layer every agb node shares: helpers, QoS profiles, the loop link (start-up handshake, pairing), the loop key (MACs) and /diagnostics.</description>
  <maintainer email="agb@example.org">agb developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>agb_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
