<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_detector</name>
  <version>0.1.0</version>
  <description>The detector node that turns a camera's video and its PTZ state into drone sightings (OpenCV), and `segame detect`, the same pipeline on a recording and its pan log.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>segame_msgs</exec_depend>
  <exec_depend>segame_common</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-av</exec_depend>  <!-- PyAV: decoding with the stream's timestamps -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>  <!-- segame detect: progress on long runs -->
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>  <!-- segame detect-train: fits the clutter classifier -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
