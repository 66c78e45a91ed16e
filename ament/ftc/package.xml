<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ftc</name>
  <version>0.1.0</version>
  <description>The ftc node binaries (panda_sim, ik_baseline, ppo_policy, ftc_composed, ftc_recorder) and the ftc CLI, built from the repository's Cargo workspace, with the shipped assets and default policy, for `ros2 run ftc NODE`.</description>
  <maintainer email="ftc@example.com">ftc maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <!-- The nodes speak these types over DDS; the binaries link no ROS library. -->
  <exec_depend>ftc_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
