<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>system_tests</name>
  <version>0.1.0</version>
  <description>System tests of the whole node graph: installed executables in separate processes over DDS.</description>
  <maintainer email="maintainers@pareto-stiffness.dev">Pareto stiffness maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>altitude_lqr</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>quad_sim</test_depend>
  <test_depend>pareto_planner</test_depend>
  <test_depend>analysis</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>rcl_interfaces</test_depend>
  <test_depend>nav_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-rosbags</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>mcap</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
