<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kcs_experiments</name>
  <version>0.1.0</version>
  <description>Experiments: node process management, the scenario runner, the comparison of recordings and its report, the main job (demo).</description>
  <maintainer email="maintainers@kcs-autopilot.org">KCS autopilot maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>kcs_interfaces</exec_depend>
  <exec_depend>kcs_common</exec_depend>
  <exec_depend>kcs_sim</exec_depend>
  <exec_depend>kcs_guidance</exec_depend>
  <exec_depend>kcs_nmpc</exec_depend>
  <exec_depend>kcs_drl_agent</exec_depend>
  <exec_depend>kcs_recording</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
