<?xml version="1.0"?>
<!-- A fleet: formations /f1 … /fN, every node of every formation started with the same params
     file, one recorder of all their topics and one fleet_monitor (their health on
     /diagnostics_agg: `fracmon fleet` shows it).

       ros2 launch fracmon_ros fleet.launch.xml                       # /f1 … /f4 in 2 hosts
       ros2 launch fracmon_ros fleet.launch.xml formations:=100 hosts:=2
       ros2 launch fracmon_ros fleet.launch.xml formations:=100 hosts:=4 discovery_server:=127.0.0.1:11811
       ros2 launch fracmon_ros fleet.launch.xml formations:=2 hosts:=0 record:=false
       ros2 launch fracmon_ros fleet.launch.xml formations:=6 params_file:=runs/STAMP/params.yaml

     hosts:=K (1 … 8) runs the formations' nodes in K formation_host processes (one DDS
     participant each), formation i on host 1 + (i-1) mod K; every node keeps its name
     (/f37/network_sim), parameters and services. Each host staggers its formations' sweeps
     over one hop (its spread_starts: start_phase j/n of a hop for its j-th of n formations),
     so that their estimates do not come all at once. A host that dies is started again
     (respawn:=true), with its formations. hosts:=0 starts every node as its own process
     instead (at most 8 formations).

     discovery_server:=ADDRESS:PORT starts a Fast DDS Discovery Server (`fastdds discovery`)
     there and makes every process of the fleet its client (ROS_DISCOVERY_SERVER); `ros2 node
     list` and other whole-graph tools then need ROS_SUPER_CLIENT=TRUE and the same
     ROS_DISCOVERY_SERVER.  See docs/fleet.md.

     config/fleet.yaml lists four formations (/f1 tree, spring damage; /f2 tree, healthy;
     /f3 tree, damper damage; /f4 ladder): with it, formations beyond 4 get only its common
     settings (the healthy 7-layer tree).  `fracmon demo` with N formations cycles through the
     listed formations instead and writes the file each node got to runs/STAMP/params.yaml, which
     starts the same N formations here.  The damage schedules (the /fK/fracmon_demo entries)
     are run by `fracmon demo`: against formations launched here by `fracmon demo` with
     N formations and attach (see `fracmon demo help`), or inject by hand, e.g.
       fracmon param set /f1/network_sim damage "[spring:1:1=0.1]"  -->
<launch>
  <arg name="formations" default="4" description="number of formations /f1 … /fN"/>
  <arg name="hosts" default="2"
       description="formation host processes (1 … 8, formation i on host 1 + (i-1) mod K); 0 = a process per node (at most 8 formations)"/>
  <arg name="respawn" default="true" description="start a formation host again when it dies"/>
  <arg name="discovery_server" default=""
       description="ADDRESS:PORT of a Fast DDS Discovery Server to start and use; empty = simple discovery"/>
  <arg name="params_file" default="$(find-pkg-share fracmon_ros)/config/fleet.yaml"
       description="params file of every node of every formation"/>
  <arg name="record" default="true" description="one recorder of every topic (the excitations wait for it)"/>
  <arg name="bag" default="" description="recorder output directory; empty = runs/TIME/bag"/>
  <arg name="fleet_monitor" default="true" description="also start fleet_monitor"/>
  <let name="listeners" value="$(eval '2 if \'$(var record)\'.lower() == \'true\' else 1')"/>
  <!-- a formation host's close budget is 0.08 s per node (formation_host.CLOSE_PER_NODE, 3 per
       formation), at least 3 s: launch waits that long (at least its usual 5 s) before SIGTERM -->
  <let name="sigterm_timeout"
       value="$(eval 'max(5.0, 1.0 + 0.24 * -(-$(var formations) // max(1, $(var hosts))))')"/>

  <set_env name="ROS_DISCOVERY_SERVER" value="$(var discovery_server)"
           if="$(eval '\'true\' if \'$(var discovery_server)\' else \'false\'')"/>
  <executable cmd="fastdds discovery -i 0 -l $(eval '\'$(var discovery_server)\'.rpartition(\':\')[0]') -p $(eval '\'$(var discovery_server)\'.rpartition(\':\')[2]')"
              name="discovery_server" output="screen"
              if="$(eval '\'true\' if \'$(var discovery_server)\' else \'false\'')"/>

  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 1 else \'false\'')">
    <arg name="namespace" value="/f1"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 2 else \'false\'')">
    <arg name="namespace" value="/f2"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 3 else \'false\'')">
    <arg name="namespace" value="/f3"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 4 else \'false\'')">
    <arg name="namespace" value="/f4"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 5 else \'false\'')">
    <arg name="namespace" value="/f5"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 6 else \'false\'')">
    <arg name="namespace" value="/f6"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 7 else \'false\'')">
    <arg name="namespace" value="/f7"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>
  <include file="$(find-pkg-share fracmon_ros)/launch/formation.launch.xml"
           if="$(eval '\'true\' if $(var hosts) == 0 and $(var formations) >= 8 else \'false\'')">
    <arg name="namespace" value="/f8"/>
    <arg name="params_file" value="$(var params_file)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="start_recorder" value="false"/>
  </include>

  <node pkg="fracmon_ros" exec="formation_host" name="host1" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 1 and $(var formations) >= 1 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(1, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host2" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 2 and $(var formations) >= 2 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(2, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host3" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 3 and $(var formations) >= 3 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(3, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host4" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 4 and $(var formations) >= 4 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(4, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host5" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 5 and $(var formations) >= 5 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(5, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host6" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 6 and $(var formations) >= 6 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(6, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host7" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 7 and $(var formations) >= 7 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(7, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="formation_host" name="host8" output="screen"
        respawn="$(var respawn)" respawn_delay="2.0"
        ros_args="-p min_subscribers:=$(var listeners) -p min_response_subscribers:=$(var listeners)"
        if="$(eval '\'true\' if $(var hosts) >= 8 and $(var formations) >= 8 else \'false\'')">
    <param from="$(var params_file)"/>
    <param name="formations"
           value="$(eval '\'[\' + \',\'.join(\'/f%d\' % i for i in range(8, $(var formations) + 1, max(1, $(var hosts)))) + \']\'')"/>
  </node>

  <!-- the recorder records every topic: with a discovery server it must learn of them all -->
  <node pkg="fracmon_ros" exec="recorder" name="recorder" output="screen" if="$(var record)">
    <param name="output" value="$(var bag)"/>
    <env name="ROS_SUPER_CLIENT"
         value="$(eval '\'TRUE\' if \'$(var discovery_server)\' else \'FALSE\'')"/>
  </node>
  <node pkg="fracmon_ros" exec="fleet_monitor" name="fleet_monitor" output="screen"
        if="$(var fleet_monitor)"/>
</launch>
