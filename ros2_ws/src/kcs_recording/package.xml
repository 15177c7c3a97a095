<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kcs_recording</name>
  <version>0.1.0</version>
  <description>Recording of the graph to MCAP (rosbag2 folders), replay, and the bag reader the comparison uses.</description>
  <maintainer email="maintainers@kcs-autopilot.org">KCS autopilot maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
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
