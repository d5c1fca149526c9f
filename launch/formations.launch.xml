<?xml version="1.0"?>
<!-- Two formations side by side, each its own namespace, params file and identifier: the
     coverage tree (/coverage, config/demo.yaml) and the driving ladder (/driving,
     config/ladder.yaml), and optionally one recorder of both.

       ros2 launch fracmon_ros formations.launch.xml
       ros2 launch fracmon_ros formations.launch.xml record:=true bag:=runs/two/bag  -->
<launch>
  <arg name="coverage_params" default="$(find-pkg-share fracmon_ros)/config/demo.yaml"
       description="params file of the /coverage formation"/>
  <arg name="driving_params" default="$(find-pkg-share fracmon_ros)/config/ladder.yaml"
       description="params file of the /driving formation"/>
  <arg name="record" default="false" description="also start one recorder of every topic"/>
  <arg name="bag" default="" description="recorder output directory; empty = runs/TIME/bag"/>

  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml">
    <arg name="namespace" value="/coverage"/>
    <arg name="params_file" value="$(var coverage_params)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="bag" value="$(var bag)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml">
    <arg name="namespace" value="/driving"/>
    <arg name="params_file" value="$(var driving_params)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="bag" value="$(var bag)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <node pkg="fracmon_ros" exec="recorder" name="recorder" output="screen" if="$(var record)">
    <param name="output" value="$(var bag)"/>
  </node>
</launch>
