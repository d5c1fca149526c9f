<?xml version="1.0"?>
<!-- Replay of a recorded formation into a fresh identifier: bag_player plays the bag's
     excitation plan and response blocks (not the recorded estimates and alerts, which the new
     identifier publishes again), once the identifier subscribes.

       ros2 launch fracmon_ros replay.launch.xml bag:=runs/TIME/bag
       ros2 launch fracmon_ros replay.launch.xml bag:=BAG namespace:=/driving scenario:=ladder

     namespace must be the one the bag was recorded under (the topics in the bag are absolute). -->
<launch>
  <arg name="bag" default="bag" description="rosbag2 directory (or .mcap file) to play"/>
  <arg name="namespace" default="/coverage" description="namespace the bag was recorded under"/>
  <arg name="scenario" default="demo" description="config/SCENARIO.yaml of the recording"/>
  <arg name="params_file" default="$(find-pkg-share fracmon_ros)/config/$(var scenario).yaml"
       description="params file of the identifier (overrides scenario)"/>
  <arg name="rate" default="1.0" description="playback speed factor; 0 = as fast as possible"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="fracmon_ros" exec="identifier" name="identifier" output="screen">
      <param from="$(var params_file)"/>
    </node>
    <node pkg="fracmon_ros" exec="bag_player" name="bag_player" output="screen">
      <param name="bag" value="$(var bag)"/>
      <param name="rate" value="$(var rate)"/>
      <param name="topics" value="[$(var namespace)/excitation/plan, $(var namespace)/response]"/>
      <param name="wait_for_topics" value="[$(var namespace)/response]"/>
    </node>
  </group>
</launch>
