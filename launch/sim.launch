<launch>
  <!-- The testbed in simulation: the stub stands in for FL-AIR, the JetBots and Optitrack;
       every other node is the one a lab runs. Time is the stub's (/use_sim_time). -->
  <arg name="scenario" default="triangle_top" doc="shipped scenario name or scenario file"/>
  <arg name="mode" default="ideal" doc="ideal (APF on) or no_apf (no repulsion)"/>
  <arg name="gains" default="" doc="gains file or config; empty: the scenario's. A file with K_I (gains --integral, e.g. config/gains_experiment_integral.yaml): the drone controller runs the PI law"/>
  <arg name="rate" default="1.0" doc="real-time factor of the stub (faster than real time above 1; beyond 3 without pacing the stub warns: not measured faithful on a busy 2-core machine)"/>
  <arg name="max_lag" default="0.04" doc="pacing: the stub never runs more than this (s of simulated time, default two control periods) ahead of the controllers' newest command stamps, so a busy machine runs slower instead of unfaithfully; 0: no pacing, the rate kept whatever the station does (docs/reliability.md, 'Stress campaign and pacing')"/>
  <arg name="record" default="false" doc="rosbag record into bag_dir"/>
  <arg name="bag_dir" default="$(find airground_formation)/bags" doc="folder of recorded bags"/>
  <arg name="rviz" default="false" doc="start rviz with config/formation.rviz"/>
  <arg name="hold_time" default="0" doc="end the launch once the formation held this long (s); 0: never"/>
  <arg name="duration" default="0" doc="end the launch after this many seconds of formation data; 0: never"/>
  <arg name="noise" default="0.0002" doc="mocap position noise (m)"/>
  <arg name="latency" default="0.0" doc="mocap latency (s)"/>
  <arg name="dropout" default="0.0" doc="probability that a mocap sample is lost"/>
  <arg name="watchdog" default="0.25" doc="robots' command watchdog (s)"/>
  <arg name="command_latency" default="0" doc="the command link's delay in the stub: each command acts this many seconds of simulated time after the stub received it, for every body (0.12) or per body (g1=0.12,g2=0.12,drone=0.12; a body left out: 0), and the robots' guard allows for it (its limits grow by 2 v_max x the robots' larger delay: docs/safety.md, 'The link's delay'); 0: at once (docs/study.md, 'A command delay in the study and the stub')"/>
  <arg name="stale_timeout" default="0.1" doc="a pose older than this (s of sim time, whatever the rate) is stale"/>
  <arg name="stub_args" default="" doc="more stub options (e.g. --blackout g1:10:10.5)"/>
  <arg name="command_port" default="7410"/>
  <arg name="mocap_port" default="7411" doc="UDP port of the stub's CLOCK datagrams (and of its POSE datagrams with mocap_format:=datagram)"/>
  <arg name="mocap_format" default="natnet" doc="natnet: the stub plays Motive and the relay reads NatNet; datagram: the package's POSE datagrams"/>
  <arg name="natnet_version" default="3.1" doc="NatNet version the stub streams: 3.0, 3.1 (Motive 2.x), 4.0, 4.1, 4.2 (Motive 3.x)"/>
  <arg name="natnet_command_port" default="1510" doc="UDP port of the stub's NatNet command channel"/>
  <arg name="natnet_data_port" default="1511" doc="UDP port NatNet frames are sent to"/>
  <arg name="multicast_group" default="" doc="empty: NatNet unicast; a group (239.255.42.99): multicast on the loopback"/>
  <arg name="up_axis" default="y" doc="Motive's streaming up axis the stub uses and the relay converts from: y or z"/>
  <arg name="stub_multicast" value="$(eval ('--multicast --multicast-group ' + arg('multicast_group')) if arg('multicast_group') else '')"/>
  <arg name="key_file" default="$(eval optenv('AIRGROUND_KEY_FILE', dirname() + '/../.keys/sim.key'))" doc="path of the command links' key file (keygen --out FILE; mode 0600): the stub and the bridge sign and check every frame; default: the environment's AIRGROUND_KEY_FILE (the tests set their own), else .keys/sim.key, the key make run makes for its simulation; empty: no key, and the stub and the bridge refuse to start unless insecure:=true. A path, never the key"/>
  <arg name="insecure" default="false" doc="true: the stub and the bridge accept unsigned frames (old peers), with a warning; with key_file empty the links are unsigned, anyone on the machine can drive the simulated robots"/>
  <arg name="stub_key" value="$(eval ('--key-file ' + arg('key_file')) if arg('key_file') else '')"/>
  <arg name="stub_insecure" value="$(eval '--insecure' if arg('insecure') else '')"/>
  <arg name="respawn" default="true" doc="respawn a controller that dies"/>
  <arg name="respawn_delay" default="0" doc="seconds roslaunch waits before it respawns a dead controller"/>
  <arg name="jammer" default="false" doc="the scenario has a jammer robot: bridge its /jammer/cmd_vel"/>
  <arg name="jammer_script" default="false" doc="drive the jammer along the scenario's jammer.path (needs jammer:=true)"/>
  <arg name="update_frequency" default="120" doc="relay: publish each body at most this often (Hz of sim time)"/>
  <arg name="guard" default="true" doc="the collision guard on the robots' commands (beyond the paper; docs/safety.md)"/>
  <arg name="avoidance" default="" doc="between the ground robots: paper (the APF (26)-(28); G2 yields to G1 in the guard) or safe (no repulsion between the robots, a circulation, the reciprocal guard: every feasible shape forms; needs guard:=true; docs/safety.md); empty: the scenario's avoidance key (paper when it has none)"/>
  <arg name="auto_start" default="true" doc="start as soon as every agent is ready; false: wait for 'rosservice call /formation/start'"/>
  <arg name="start_barrier" default="true" doc="false: controllers command at once, without waiting for the start (tests only)"/>
  <arg name="stop_drone" default="hover" doc="what the drone does on /formation/stop: hover or land"/>
  <arg name="delay_drone" default="0" doc="seconds by which the drone controller's process start is delayed (tests)"/>
  <arg name="delay_g1" default="0" doc="seconds by which G1's controller's process start is delayed (tests)"/>
  <arg name="delay_g2" default="0" doc="seconds by which G2's controller's process start is delayed (tests)"/>
  <arg name="gate_g1" default="" doc="a ROS parameter that G1's controller's process waits to be true before it starts (tests: the checker releases it)"/>
  <arg name="gate_g2" default="" doc="the same for G2's controller (tests)"/>
  <arg name="delay_bridge" default="0" doc="seconds by which the tcp_bridge's process start is delayed (tests)"/>
  <arg name="wait_for_links" default="true" doc="the start also waits for the bridge's link to every agent's robot; false: controllers only (tests)"/>
  <arg name="stub" default="true" doc="false: no stub node (a bench runs its own on the same ports, e.g. bench/bench_latency.py)"/>
  <arg name="trigger" default="timer" doc="controllers: timer (a step at each 1/dt tick) or pose (on the first pose at or after each period boundary, the timer a watchdog; docs/protocol.md, 'The loop's latency')"/>
  <arg name="publish_steps" default="false" doc="controllers: a ControlStep per step on /drone/control_step, /g1/control_step, /g2/control_step (diagnostics)"/>
  <arg name="record_topics" value="/vrpn_client_node/drone/pose /vrpn_client_node/g1/pose
              /vrpn_client_node/g2/pose /vrpn_client_node/jammer/pose /drone/cmd_attitude
              /g1/cmd_vel /g2/cmd_vel /g1/guard /g2/guard /jammer/cmd_vel /formation/error
              /formation/state
              /formation/obstacle_distances /obstacles /bridge/drone/status /bridge/g1/status
              /bridge/g2/status"/>

  <param name="/use_sim_time" value="true"/>
  <param name="/start_barrier" value="$(arg start_barrier)"/>

  <node if="$(arg stub)" name="stub" pkg="airground_formation" type="stub" output="screen"
        args="--scenario $(arg scenario) --rate $(arg rate) --command-port $(arg command_port)
              --mocap-port $(arg mocap_port) --noise $(arg noise) --latency $(arg latency)
              --dropout $(arg dropout) --watchdog $(arg watchdog) --max-lag $(arg max_lag)
              --command-latency $(arg command_latency)
              --mocap-format $(arg mocap_format) --natnet-version $(arg natnet_version)
              --natnet-command-port $(arg natnet_command_port)
              --natnet-data-port $(arg natnet_data_port) --up-axis $(arg up_axis)
              $(arg stub_multicast) $(arg stub_key) $(arg stub_insecure) $(arg stub_args)"/>

  <node name="mocap_relay" pkg="airground_formation" type="mocap_relay">
    <param name="source" value="$(arg mocap_format)"/>
    <param name="server" value="127.0.0.1"/>
    <param name="command_port" value="$(arg natnet_command_port)"/>
    <param name="data_port" value="$(arg natnet_data_port)"/>
    <param name="multicast_group" type="str" value="$(arg multicast_group)"/>
    <param name="local_address" value="127.0.0.1"/>
    <param name="up_axis" value="$(arg up_axis)"/>
    <param name="natnet_version" type="str" value="$(arg natnet_version)"/>
    <param name="port" value="$(arg mocap_port)"/>
    <param name="publish_clock" value="true"/>
    <param name="stamp" value="sender"/>
    <param name="update_frequency" value="$(arg update_frequency)"/>
    <param name="stale_timeout" value="$(arg stale_timeout)"/>
  </node>

  <group>
    <node name="drone_controller" pkg="airground_formation" type="drone_controller"
          respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)"
          launch-prefix="bash -c 'sleep $(arg delay_drone); $0 $@'">
      <param name="scenario" value="$(arg scenario)"/>
      <param name="trigger" value="$(arg trigger)"/>
      <param name="publish_steps" value="$(arg publish_steps)"/>
      <param name="stale_timeout" value="$(arg stale_timeout)"/>
      <param name="gains" value="$(arg gains)"/>
    </node>
    <node name="g1_controller" pkg="airground_formation" type="ground_controller"
          respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)"
          launch-prefix="bash -c 'sleep $(arg delay_g1); [ -z &quot;$(arg gate_g1)&quot; ] || $(find airground_formation)/test/rostest/wait_for_release.py $(arg gate_g1) || exit 1; exec $0 $@'">
      <param name="role" value="g1"/>
      <param name="scenario" value="$(arg scenario)"/>
      <param name="trigger" value="$(arg trigger)"/>
      <param name="publish_steps" value="$(arg publish_steps)"/>
      <param name="stale_timeout" value="$(arg stale_timeout)"/>
      <param name="gains" value="$(arg gains)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="guard" value="$(arg guard)"/>
      <param name="avoidance" type="str" value="$(arg avoidance)"/>
      <param name="command_latency" type="str" value="$(arg command_latency)"/>
    </node>
    <node name="g2_controller" pkg="airground_formation" type="ground_controller"
          respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)"
          launch-prefix="bash -c 'sleep $(arg delay_g2); [ -z &quot;$(arg gate_g2)&quot; ] || $(find airground_formation)/test/rostest/wait_for_release.py $(arg gate_g2) || exit 1; exec $0 $@'">
      <param name="role" value="g2"/>
      <param name="scenario" value="$(arg scenario)"/>
      <param name="trigger" value="$(arg trigger)"/>
      <param name="publish_steps" value="$(arg publish_steps)"/>
      <param name="stale_timeout" value="$(arg stale_timeout)"/>
      <param name="gains" value="$(arg gains)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="guard" value="$(arg guard)"/>
      <param name="avoidance" type="str" value="$(arg avoidance)"/>
      <param name="command_latency" type="str" value="$(arg command_latency)"/>
    </node>
    <node name="formation_supervisor" pkg="airground_formation" type="formation_supervisor"
          output="screen">
      <param name="auto_start" value="$(arg auto_start)"/>
      <param name="wait_for_links" value="$(arg wait_for_links)"/>
      <param if="$(arg record)" name="recorder" value="/recorder"/>
      <rosparam if="$(arg record)" param="record_topics" subst_value="true">$(eval str(arg('record_topics').split()))</rosparam>
    </node>
    <node name="obstacles" pkg="airground_formation" type="obstacles">
      <param name="scenario" value="$(arg scenario)"/>
    </node>
    <node name="formation_monitor" pkg="airground_formation" type="formation_monitor"
          output="screen" required="$(eval float(arg('hold_time')) > 0 or float(arg('duration')) > 0)">
      <param name="scenario" value="$(arg scenario)"/>
      <param name="stale_timeout" value="$(arg stale_timeout)"/>
      <param name="gains" value="$(arg gains)"/>
      <param name="hold_time" value="$(arg hold_time)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="duration" value="$(arg duration)"/>
    </node>
  </group>

  <group if="$(arg jammer)">
    <node if="$(arg jammer_script)" name="jammer_script" pkg="airground_formation" type="jammer_script">
      <param name="scenario" value="$(arg scenario)"/>
    </node>
  </group>

  <node name="tcp_bridge" pkg="airground_formation" type="tcp_bridge"
        launch-prefix="bash -c 'sleep $(arg delay_bridge); $0 $@'">
    <param name="host" value="127.0.0.1"/>
    <param name="port" value="$(arg command_port)"/>
    <param name="stop_drone" value="$(arg stop_drone)"/>
    <param name="key_file" value="$(arg key_file)"/>
    <param name="insecure" value="$(arg insecure)"/>
    <rosparam if="$(arg jammer)" param="bodies">[drone, g1, g2, jammer]</rosparam>
  </node>

  <node if="$(arg record)" name="recorder" pkg="rosbag" type="record"
        args="-o $(arg bag_dir)/$(arg scenario) $(arg record_topics)"/>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz"
        args="-d $(find airground_formation)/config/formation.rviz"/>
</launch>
