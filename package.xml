<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cp_walking</name>
  <version>0.1.0</version>
  <description>
    Capture Point walking for a position-controlled biped (Englsberger and Ott, extended CP
    tracking controller) as a ROS 2 node graph with a MuJoCo simulation bridge.
  </description>
  <maintainer email="cp-walking@example.com">cp_walking developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Run dependencies. Each entry of setup.py's install_requires is here: with its rosdep key
       where one exists, else in the pip-only list below (test/test_package_xml.py checks). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- the interface package of this repository (resource/cp_walking_msgs), built into the
       venv by cp_walking/bootstrap.py; in a colcon workspace build it alongside -->
  <exec_depend>cp_walking_msgs</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip-only (no rosdep key; installed by `pip install .` / cp_walking/bootstrap.py):
       mujoco mcap mcap-ros2-support rosbags imageio-ffmpeg foxglove-sdk example-robot-data -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
