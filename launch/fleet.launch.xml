<?xml version="1.0"?>
<!-- A fleet: formations /f1 … /fN (N = formations, at most 8), every node of every formation
     started with the same params file, one recorder of all their topics and one fleet_monitor
     (their health on /diagnostics_agg: `fracmon fleet` shows it).

       ros2 launch fracmon_ros fleet.launch.xml                       # /f1 … /f4
       ros2 launch fracmon_ros fleet.launch.xml formations:=2 record:=false
       ros2 launch fracmon_ros fleet.launch.xml formations:=6 params_file:=runs/STAMP/params.yaml

     config/fleet.yaml lists four formations (/f1 tree, spring damage; /f2 tree, healthy;
     /f3 tree, damper damage; /f4 ladder): with it, formations beyond 4 get only its common
     settings (the healthy 7-layer tree).  `fracmon demo` with N formations cycles through the
     listed formations instead and writes the file each node got to runs/STAMP/params.yaml, which
     starts the same N formations here.  The damage schedules (the /fK/fracmon_demo entries)
     are run by `fracmon demo`: against formations launched here by `fracmon demo` with
     N formations and attach (see `fracmon demo help`), or inject by hand, e.g.
       fracmon param set /f1/network_sim damage "[spring:1:1=0.1]"  -->
<launch>
  <arg name="formations" default="4" description="number of formations /f1 … /fN (1 … 8)"/>
  <arg name="params_file" default="$(find-pkg-share fracmon_ros)/config/fleet.yaml"
       description="params file of every node of every formation"/>
  <arg name="record" default="true" description="one recorder of every topic (the excitations wait for it)"/>
  <arg name="bag" default="" description="recorder output directory; empty = runs/TIME/bag"/>
  <arg name="fleet_monitor" default="true" description="also start fleet_monitor"/>

  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 1 else \'false\'')">
    <arg name="namespace" value="/f1"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 2 else \'false\'')">
    <arg name="namespace" value="/f2"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 3 else \'false\'')">
    <arg name="namespace" value="/f3"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 4 else \'false\'')">
    <arg name="namespace" value="/f4"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 5 else \'false\'')">
    <arg name="namespace" value="/f5"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 6 else \'false\'')">
    <arg name="namespace" value="/f6"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 7 else \'false\'')">
    <arg name="namespace" value="/f7"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var formations) >= 8 else \'false\'')">
    <arg name="namespace" value="/f8"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>

  <node pkg="fracmon_ros" exec="recorder" name="recorder" output="screen" if="$(var record)">
    <param name="output" value="$(var bag)"/>
  </node>
  <node pkg="fracmon_ros" exec="fleet_monitor" name="fleet_monitor" output="screen"
        if="$(var fleet_monitor)"/>
</launch>
