<launch>
  <!-- The testbed in the lab: the same nodes as sim.launch, without the stub. Poses come
       from Optitrack (through this package's relay, or vrpn_client_ros / natnet_ros_cpp
       publishing /vrpn_client_node/<body>/pose), commands go to the real robots over TCP.
       Wall-clock time. See docs/lab.md. -->
  <arg name="scenario" default="triangle_top"/>
  <arg name="mode" default="ideal" doc="ideal or no_apf"/>
  <arg name="gains" default="$(find airground_formation)/config/gains_experiment.yaml"/>
  <arg name="record" default="false"/>
  <arg name="bag_dir" default="$(find airground_formation)/bags"/>
  <arg name="rviz" default="false"/>
  <arg name="relay" default="true" doc="start this package's mocap relay (false with vrpn_client_ros)"/>
  <arg name="mocap_bind" default="127.0.0.1" doc="address the relay listens on for mocap datagrams (mocap_format:=datagram); the default of natnet_local"/>
  <arg name="mocap_port" default="7411" doc="UDP port of the POSE datagrams (mocap_format:=datagram)"/>
  <arg name="mocap_format" default="natnet" doc="natnet: the relay talks to Motive (NatNet); datagram: it reads POSE datagrams on mocap_bind:mocap_port"/>
  <arg name="natnet_server" default="127.0.0.1" doc="Motive's address (its NatNet command port)"/>
  <arg name="natnet_command_port" default="1510" doc="Motive's command port"/>
  <arg name="natnet_data_port" default="1511" doc="Motive's data port (frames arrive there)"/>
  <arg name="multicast_group" default="239.255.42.99" doc="Motive's multicast group; unicast (or none): Motive streams unicast (roslaunch ignores an empty multicast_group:=)"/>
  <arg name="natnet_local" default="$(arg mocap_bind)" doc="the station's address on Motive's network (sockets bind there; multicast is joined on its interface)"/>
  <arg name="up_axis" default="y" doc="Motive's streaming up axis: y (its default) or z"/>
  <arg name="bodies_map" default="{}" doc="Motive rigid-body name or streaming ID (digits, quoted) to body, e.g. {Quad1: drone, '7': g1}; bodies not mapped: the rigid body of that name"/>
  <arg name="natnet_version" default="3.1" doc="NatNet version assumed for frames before Motive's server info"/>
  <arg name="drop_before_server_info" default="false" doc="drop frames until Motive's server info says the NatNet version"/>
  <arg name="drone_peer" default="127.0.0.1:7410" doc="FL-AIR bridge on the drone's ground link"/>
  <arg name="g1_peer" default="127.0.0.1:7410" doc="JetBot G1 driver, host:port"/>
  <arg name="g2_peer" default="127.0.0.1:7410" doc="JetBot G2 driver, host:port"/>
  <arg name="jammer_peer" default="127.0.0.1:7410" doc="the jammer robot's driver, host:port"/>
  <arg name="jammer" default="false" doc="bridge /jammer/cmd_vel to the jammer robot at jammer_peer"/>
  <arg name="stale_timeout" default="0.1"/>
  <arg name="hold_time" default="0" doc="end the launch once the formation held this long (s); 0: never"/>
  <arg name="duration" default="0" doc="end the launch after this many seconds of formation data; 0: never"/>
  <arg name="command_latency" default="0" doc="the command link's delay (s) the robots' guard allows for, every body (0.12) or per body (g1=0.12,g2=0.12): its limits grow by 2 v_max x the robots' larger delay, and the tightest feasible shape with them (docs/safety.md, 'The link's delay'); 0: the loop's own delay only"/>
  <arg name="guard" default="true" doc="the collision guard on the robots' commands (beyond the paper; docs/safety.md)"/>
  <arg name="avoidance" default="" doc="between the ground robots: paper (the APF (26)-(28); G2 yields to G1 in the guard) or safe (no repulsion between the robots, a circulation, the reciprocal guard: every feasible shape forms; needs guard:=true; docs/safety.md); empty: the scenario's avoidance key (paper when it has none)"/>
  <arg name="auto_start" default="false" doc="false: the operator starts with 'rosservice call /formation/start' once every agent is ready; true: start as soon as they are"/>
  <arg name="stop_drone" default="hover" doc="what the drone does on /formation/stop: hover or land"/>
  <arg name="key_file" default="" doc="path of the fleet's key file (keygen --out FILE; mode 0600), the one the robots' --key-file reads: the bridge signs every command frame; empty: the bridge refuses to start unless insecure:=true. A path, never the key"/>
  <arg name="insecure" default="false" doc="true: the bridge accepts unsigned frames (old robots), with a warning; with key_file empty its links are unsigned (robots with a key refuse them)"/>

  <param name="/use_sim_time" value="false"/>

  <node if="$(arg relay)" name="mocap_relay" pkg="airground_formation" type="mocap_relay">
    <param name="source" value="$(arg mocap_format)"/>
    <param name="server" value="$(arg natnet_server)"/>
    <param name="command_port" value="$(arg natnet_command_port)"/>
    <param name="data_port" value="$(arg natnet_data_port)"/>
    <param name="multicast_group" type="str" value="$(arg multicast_group)"/>
    <param name="local_address" value="$(arg natnet_local)"/>
    <param name="up_axis" value="$(arg up_axis)"/>
    <rosparam if="$(eval arg('bodies_map').strip() not in ('', '{}'))" param="bodies_map" subst_value="true">$(arg bodies_map)</rosparam>
    <param name="natnet_version" type="str" value="$(arg natnet_version)"/>
    <param name="drop_before_server_info" value="$(arg drop_before_server_info)"/>
    <param name="bind" value="$(arg mocap_bind)"/>
    <param name="port" value="$(arg mocap_port)"/>
    <param name="publish_clock" value="false"/>
    <param name="stamp" value="receipt"/>
  </node>

  <node name="drone_controller" pkg="airground_formation" type="drone_controller" respawn="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="gains" value="$(arg gains)"/>
    <param name="stale_timeout" value="$(arg stale_timeout)"/>
  </node>
  <node name="g1_controller" pkg="airground_formation" type="ground_controller" respawn="true">
    <param name="role" value="g1"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="gains" value="$(arg gains)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="stale_timeout" value="$(arg stale_timeout)"/>
    <param name="guard" value="$(arg guard)"/>
    <param name="avoidance" type="str" value="$(arg avoidance)"/>
    <param name="command_latency" type="str" value="$(arg command_latency)"/>
  </node>
  <node name="g2_controller" pkg="airground_formation" type="ground_controller" respawn="true">
    <param name="role" value="g2"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="gains" value="$(arg gains)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="stale_timeout" value="$(arg stale_timeout)"/>
    <param name="guard" value="$(arg guard)"/>
    <param name="avoidance" type="str" value="$(arg avoidance)"/>
    <param name="command_latency" type="str" value="$(arg command_latency)"/>
  </node>
  <node name="formation_supervisor" pkg="airground_formation" type="formation_supervisor"
        output="screen">
    <param name="auto_start" value="$(arg auto_start)"/>
    <param if="$(arg record)" name="recorder" value="/recorder"/>
    <rosparam if="$(arg record)" param="record_topics">[/vrpn_client_node/drone/pose,
      /vrpn_client_node/g1/pose, /vrpn_client_node/g2/pose, /vrpn_client_node/jammer/pose,
      /drone/cmd_attitude, /g1/cmd_vel, /g2/cmd_vel, /g1/guard, /g2/guard, /jammer/cmd_vel,
      /formation/error,
      /formation/state, /formation/obstacle_distances, /obstacles, /bridge/drone/status,
      /bridge/g1/status, /bridge/g2/status]</rosparam>
  </node>
  <node name="obstacles" pkg="airground_formation" type="obstacles">
    <param name="scenario" value="$(arg scenario)"/>
  </node>
  <node name="formation_monitor" pkg="airground_formation" type="formation_monitor"
        output="screen" required="$(eval float(arg('hold_time')) > 0 or float(arg('duration')) > 0)">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="gains" value="$(arg gains)"/>
    <param name="hold_time" value="$(arg hold_time)"/>
    <param name="duration" value="$(arg duration)"/>
  </node>
  <node name="tcp_bridge" pkg="airground_formation" type="tcp_bridge">
    <rosparam unless="$(arg jammer)" param="bodies">[drone, g1, g2]</rosparam>
    <rosparam if="$(arg jammer)" param="bodies">[drone, g1, g2, jammer]</rosparam>
    <param name="peers/drone" value="$(arg drone_peer)"/>
    <param name="peers/g1" value="$(arg g1_peer)"/>
    <param name="peers/g2" value="$(arg g2_peer)"/>
    <param name="peers/jammer" value="$(arg jammer_peer)"/>
    <param name="stop_drone" value="$(arg stop_drone)"/>
    <param name="key_file" value="$(arg key_file)"/>
    <param name="insecure" value="$(arg insecure)"/>
  </node>

  <node if="$(arg record)" name="recorder" pkg="rosbag" type="record"
        args="-o $(arg bag_dir)/$(arg scenario) /vrpn_client_node/drone/pose
              /vrpn_client_node/g1/pose /vrpn_client_node/g2/pose /vrpn_client_node/jammer/pose
              /drone/cmd_attitude /g1/cmd_vel /g2/cmd_vel /g1/guard /g2/guard /jammer/cmd_vel
              /formation/error
              /formation/state /formation/obstacle_distances /obstacles /bridge/drone/status
              /bridge/g1/status /bridge/g2/status"/>
  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz"
        args="-d $(find airground_formation)/config/formation.rviz"/>
</launch>
