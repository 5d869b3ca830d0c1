<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_sim</name>
  <version>0.1.0</version>
  <description>The sim node (the test facility: world, drone, cameras with video, ground truth) and hardware stand-ins for tests and the demo: fake Reolink and ONVIF cameras on 127.0.0.1 over a kinematic pan model (the Reolink one optionally serving H.264 video rendered at its own pan), the renderer of the simulated facility, a fake MAVLink 2 vehicle (PX4 and ArduPilot semantics) and a fake Crazyflie (CRTP over UDP) for the red team, and an interface echo node.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>segame_msgs</exec_depend>
  <exec_depend>segame_common</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-av</exec_depend>  <!-- PyAV: libx264 for the cameras' video -->
  <exec_depend>python3-pymavlink</exec_depend>  <!-- fake_vehicle: MAVLink 2 -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
