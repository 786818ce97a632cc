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

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
