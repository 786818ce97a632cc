<?xml version="1.0"?>
<!-- Generated from ftc_arm_ros/bringup.py by ftc_arm_ros/launch_file.py; do not edit.
     Regenerate: python -m ftc_arm_ros.launch_file > launch/ftc_arm.launch.xml
     ros2 launch ftc_arm_ros ftc_arm.launch.xml [controller:=ctc] [record:=false] [bag:=DIR]
       [params_file:=FILE] [namespace:=/arm1] [respawn:=true] starts the graph of ftc_arm run. -->
<launch>
  <arg name="controller" default="ftc" description="Control law of ftc_controller (ftc_arm run --controller): a law installed here (ftc_arm laws); the file is written with those installed when it was generated"/>
  <arg name="params_file" default="$(find-pkg-share ftc_arm_ros)/config/paper.yaml" description="Parameter file every node reads first (ftc_arm run --config); launch skips a path it cannot find with only a warning, so give an absolute one"/>
  <arg name="record" default="true" description="Start bag_recorder writing the bag; the start gates wait for it only when it runs">
    <choice value="true"/>
    <choice value="false"/>
  </arg>
  <arg name="bag" default="bag" description="Folder bag_recorder writes (relative to where ros2 launch runs); it must not exist yet"/>
  <arg name="namespace" default="" description="The arm's namespace, e.g. /arm1 (empty: the root); every topic, service and the sim clock move under it (ftc_arm run --namespace)"/>
  <arg name="respawn" default="false" description="Restart arm_plant, ftc_controller, fault_injector or trajectory_generator when it exits (never the recorder); launch restarts without limit and without a checkpoint, so a restarted node starts afresh, unlike ftc_arm run --respawn N">
    <choice value="true"/>
    <choice value="false"/>
  </arg>
  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="ftc_arm_ros" exec="bag_recorder" name="bag_recorder" output="screen" if="$(var record)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <param name="output" value="$(var bag)"/>
      <param name="storage" value="mcap"/>
      <param name="wait_for_fault_injector" value="1"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="fault_injector" name="fault_injector" output="screen" respawn="$(var respawn)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="trajectory_generator" name="trajectory_generator" output="screen" respawn="$(var respawn)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="fault_detector" name="fault_detector" output="screen">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="ftc_controller" name="ftc_controller" output="screen" respawn="$(var respawn)" if="$(var record)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <param name="controller" value="$(var controller)"/>
      <param name="wait_for_readers" value="[bag_recorder]"/>
      <param name="wait_for_fault_injector" value="1"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="ftc_controller" name="ftc_controller" output="screen" respawn="$(var respawn)" unless="$(var record)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <param name="controller" value="$(var controller)"/>
      <param name="wait_for_readers" value="[]"/>
      <param name="wait_for_fault_injector" value="1"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="arm_plant" name="arm_plant" output="screen" respawn="$(var respawn)" if="$(var record)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <param name="wait_for_readers" value="[ftc_controller, fault_detector, bag_recorder]"/>
      <param name="wait_for_clock_readers" value="[fault_injector, bag_recorder]"/>
      <param name="wait_for_fault_injector" value="1"/>
      <remap from="/clock" to="clock"/>
    </node>
    <node pkg="ftc_arm_ros" exec="arm_plant" name="arm_plant" output="screen" respawn="$(var respawn)" unless="$(var record)">
      <param from="$(var params_file)"/>
      <param name="use_sim_time" value="true"/>
      <param name="wait_for_readers" value="[ftc_controller, fault_detector]"/>
      <param name="wait_for_clock_readers" value="[fault_injector]"/>
      <param name="wait_for_fault_injector" value="1"/>
      <remap from="/clock" to="clock"/>
    </node>
  </group>
</launch>
