<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ftc_arm_ros</name>
  <version>0.1.0</version>
  <description>
    Adaptive fault-tolerant control of a planar 2-DoF arm with actuator loss of effectiveness
    (Darajat et al., J. Fuzzy Systems and Control 4(1), 2026): plant simulator, trajectory
    generator, FTC controller, fault injector and rosbag2 recorder as rclpy nodes, plus offline
    reproduction of the paper's tables.
  </description>
  <maintainer email="dev@ftc-arm-ros.invalid">ftc_arm_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every module ftc_arm_ros/ imports, as its rosdep key; test/test_package_xml.py keeps this in step. -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- launch/: the Python launch file imports launch and launch_ros; the XML one needs
       launch_xml, and both the ros2 launch command (ros2launch). -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <!-- pinocchio (PyPI pin, apt ros-jazzy-pinocchio): dynamics of URDF arms (core/urdf.py). -->
  <exec_depend>pinocchio</exec_depend>
  <!-- dask[distributed] (the dask backend of ftc_arm sweep): rosdistro has no key for it yet; python3-dask-pip
       follows rosdep's pip naming (PyPI dask[distributed]) and has to be added to rosdistro's
       rosdep/python.yaml (or skipped with skip-keys) before rosdep install resolves it. -->
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- rosbags is on PyPI only; rosdep installs it with pip. -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>

  <!-- Modules only test/ and tools/ import. -->
  <!-- mcap_ros2 (PyPI mcap-ros2-support): rosdistro's key for it is mcap-ros2-support, not python3-...-pip. -->
  <test_depend>mcap-ros2-support</test_depend>
  <!-- mcap (PyPI only): rosdistro has no key for it yet; python3-mcap-pip follows rosdep's pip naming
       and has to be added to rosdistro's rosdep/python.yaml (or skipped with skip-keys) before
       rosdep install resolves it. mcap-ros2-support pulls mcap in through pip meanwhile. -->
  <test_depend>python3-mcap-pip</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
