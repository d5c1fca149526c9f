<?xml version="1.0"?>
<!-- The two-link walker with PD^q control (config/walker.yaml: kicked at sample time 10 s, it
     recovers its gait), or with probe:=true the controller probed alone so that an identifier
     recovers its order q online (config/walker_probe.yaml).

       ros2 launch fracmon_ros walker.launch.xml
       ros2 launch fracmon_ros walker.launch.xml probe:=true namespace:=/walker_probe  -->
<launch>
  <arg name="namespace" default="/walker" description="namespace of the walker's nodes and topics"/>
  <arg name="probe" default="false"
       description="probe the controller alone and identify its order (starts an identifier)"/>
  <arg name="params_file"
       default="$(find-pkg-share fracmon_ros)/config/$(eval '\'walker_probe\' if \'$(var probe)\'.lower() == \'true\' else \'walker\'').yaml"
       description="params file of walker_sim (and the identifier)"/>
  <arg name="record" default="false" description="also start a recorder in the namespace"/>
  <arg name="bag" default="" description="recorder output directory; empty = runs/TIME/bag"/>

  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="fracmon_ros" exec="recorder" name="recorder" output="screen" if="$(var record)">
      <param name="output" value="$(var bag)"/>
    </node>
    <node pkg="fracmon_ros" exec="identifier" name="identifier" output="screen"
          if="$(var probe)">
      <param from="$(var params_file)"/>
    </node>
    <node pkg="fracmon_ros" exec="walker_sim" name="walker_sim" output="screen">
      <param from="$(var params_file)"/>
    </node>
  </group>
</launch>
