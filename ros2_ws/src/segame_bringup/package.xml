<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_bringup</name>
  <version>0.1.0</version>
  <description>The facility supervisor (no ROS import): starts every node of one description file as its own process, in order, with readiness conditions, and stops them all in reverse order.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>segame_common</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>  <!-- the facility description schema -->
  <exec_depend>python3-yaml</exec_depend>  <!-- the params files the supervisor writes -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
