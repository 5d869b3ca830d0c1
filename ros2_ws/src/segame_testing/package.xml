<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_testing</name>
  <version>0.1.0</version>
  <description>What the tests and the benches share: node executables as processes, small sites for the solver (built from the bundled case study) and an attacker model written apart from the solver's, to check it against. No node imports it.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>segame_planner</exec_depend>
  <exec_depend>segame_bringup</exec_depend>  <!-- processes: nodes started through the facility supervisor -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>segame_detector</exec_depend>  <!-- centroid_clips: the detector on rendered clips -->
  <exec_depend>segame_sim</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>  <!-- splits.one_core: a bench's OpenCV single-threaded -->
  <!-- trial_dir: a trial folder written without flying (the trial report's tests) -->
  <exec_depend>segame_trial</exec_depend>
  <exec_depend>segame_viewer</exec_depend>
  <exec_depend>segame_msgs</exec_depend>
  <exec_depend>segame_common</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
