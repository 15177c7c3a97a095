<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kcs_nmpc</name>
  <version>0.1.0</version>
  <description>NMPC path follower on the KCS MMG model (CasADi, real-time iteration): the core and its benchmark command.</description>
  <maintainer email="maintainers@kcs-autopilot.org">KCS autopilot maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>kcs_interfaces</exec_depend>
  <exec_depend>kcs_common</exec_depend>
  <exec_depend>kcs_sim</exec_depend>
  <exec_depend>kcs_guidance</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- casadi (pinned) comes from requirements/*.lock; it has no apt key on every system. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
