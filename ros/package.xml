<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The manifest of social_foraging, installed to share/social_foraging/ by the root CMakeLists.txt
     (the repository root is the package social_foraging_interfaces; colcon builds both from it). -->
<package format="3">
  <name>social_foraging</name>
  <version>0.1.0</version>
  <description>Socially augmented hierarchical Q-learning for decentralized multi-robot foraging: the world_sim, robot and recorder nodes and the team's launch file.</description>
  <maintainer email="dev@social-foraging.invalid">social_foraging developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>social_foraging_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
