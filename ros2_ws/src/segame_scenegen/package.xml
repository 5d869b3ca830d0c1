<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_scenegen</name>
  <version>0.1.0</version>
  <description>A scene generator written apart from segame_sim's renderer, for measuring the detector on scenes it was not tuned on: a pinhole camera panning inside a procedural panorama (sky, clouds, buildings, swaying trees), a quadrotor and flapping birds in 3-D, sensor noise, lens distortion, rolling shutter, JPEG and H.264; each clip with its pan log, intrinsics and per-frame truth. Also the data splits' manifest. No ROS.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-av</exec_depend>  <!-- PyAV: libx264 -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
