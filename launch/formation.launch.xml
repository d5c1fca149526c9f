<?xml version="1.0"?>
<!-- One monitored formation: the excitation, the simulated network and the identifier under one
     namespace, all configured by one params file (config/<scenario>.yaml of this package).

       ros2 launch fracmon_ros formation.launch.xml
       ros2 launch fracmon_ros formation.launch.xml scenario:=ladder namespace:=/driving
       ros2 launch fracmon_ros formation.launch.xml params_file:=my.yaml record:=true

     Damage is injected at run time like in `fracmon demo`:
       ros2 param set /coverage/network_sim damage "spring:1:1=0.1"  -->
<launch>
  <arg name="namespace" default="/coverage"
       description="namespace of the formation's nodes and topics"/>
  <arg name="scenario" default="demo"
       description="config/SCENARIO.yaml of fracmon_ros: demo (tree, spring damage), tree_damper, no_damage, ladder"/>
  <arg name="params_file" default="$(find-pkg-share fracmon_ros)/config/$(var scenario).yaml"
       description="params file of all three nodes (overrides scenario)"/>
  <arg name="record" default="false"
       description="a recorder records the formation (the excitation waits for it too)"/>
  <arg name="start_recorder" default="$(var record)"
       description="start that recorder here, in the namespace (false: another launch file does)"/>
  <arg name="bag" default="" description="recorder output directory; empty = runs/TIME/bag"/>
  <!-- the excitation starts once everyone listening is subscribed, so no block is lost -->
  <let name="listeners" value="$(eval '2 if \'$(var record)\'.lower() == \'true\' else 1')"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="fracmon_ros" exec="network_sim" name="network_sim" output="screen">
      <param from="$(var params_file)"/>
    </node>
    <node pkg="fracmon_ros" exec="identifier" name="identifier" output="screen">
      <param from="$(var params_file)"/>
    </node>
    <node pkg="fracmon_ros" exec="recorder" name="recorder" output="screen"
          if="$(var start_recorder)">
      <param name="output" value="$(var bag)"/>
    </node>
    <node pkg="fracmon_ros" exec="sweep_excitation" name="sweep_excitation" output="screen">
      <param from="$(var params_file)"/>
      <param name="min_subscribers" value="$(var listeners)"/>
      <param name="min_response_subscribers" value="$(var listeners)"/>
    </node>
  </group>
</launch>
