<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>analysis</name>
  <version>0.1.0</version>
  <description>MCAP recorder and replay, offline Pareto-front analysis, spring constant (Eq. 34), figures, report and the study driver.</description>
  <maintainer email="maintainers@pareto-stiffness.dev">Pareto stiffness maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>mcap</exec_depend>
  <exec_depend>mcap_ros2</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>quad_sim</exec_depend>
  <exec_depend>altitude_lqr</exec_depend>
  <exec_depend>pareto_planner</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
