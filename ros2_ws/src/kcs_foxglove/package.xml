<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kcs_foxglove</name>
  <version>0.1.0</version>
  <description>Live view of the KCS graph: a Foxglove WebSocket bridge (foxglove-sdk) and Foxglove layouts for live and recorded runs.</description>
  <maintainer email="maintainers@kcs-autopilot.org">KCS autopilot maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>kcs_interfaces</exec_depend>
  <exec_depend>kcs_common</exec_depend>
  <exec_depend>kcs_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
