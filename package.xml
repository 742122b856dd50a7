<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzy_irl_ros</name>
  <version>0.1.0</version>
  <description>Ensemble-fuzzy inverse reinforcement learning (IRL) on ROS 2 Jazzy: simulator, expert, recorder, expert player, learner and coordinator nodes (rclpy), with rosbag2-compatible MCAP demonstrations.</description>
  <maintainer email="dev@fuzzy-irl-ros.invalid">fuzzy_irl_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>fuzzy_irl_ros_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- numba, pymunk, gymnasium, mcap, mcap-ros2-support and rosbags have no
       reliable rosdep keys: they are pinned in requirements.txt and pip-installed
       (scripts/setup_env.sh). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
