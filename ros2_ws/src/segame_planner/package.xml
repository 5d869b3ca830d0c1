<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segame_planner</name>
  <version>0.1.0</version>
  <description>Surveillance-evasion game solver (ROS-free library and segame CLI) and the planner node that publishes sensor mounts and predicted attacker paths.</description>
  <maintainer email="segame@example.com">segame developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>segame_msgs</exec_depend>
  <exec_depend>segame_common</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>  <!-- the compiled model terms (kernels.py) -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>  <!-- dask.distributed for the Monte Carlo study (pip) -->
  <exec_depend>python3-casadi-pip</exec_depend>  <!-- CasADi with IPOPT (pip) -->
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-pyproj</exec_depend>  <!-- segame export: WGS84 GeoJSON -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pypdf-pip</test_depend>  <!-- the deployment sheet's text, read back -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
