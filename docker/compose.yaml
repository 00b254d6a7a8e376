# The testbed as three containers on one network, all from docker/Dockerfile:
#   master   the ROS master (roscore)
#   stub     the stand-in for FL-AIR, the JetBots and Optitrack (not a ROS node): commands
#            on tcp stub:7410, playing Motive (NatNet, unicast) on udp stub:1510, frames to
#            the relay's address on udp 1511
#   station  the ground station, launch/lab.launch (wall-clock time), with its relay bound
#            to 0.0.0.0, asking the stub for NatNet, and its robot links pointing at the stub
#
#   docker compose -p airground_formation -f docker/compose.yaml up --build
#   SCENARIO=exp_line_segment docker-compose -p airground_formation -f docker/compose.yaml up
#
# SCENARIO must name the same shipped scenario for the stub and the station; the
# default is a Section 5 one, since lab.launch uses the experimental gains.
# The command links are signed (docs/protocol.md, "Signed frames"): the master writes a new
# key into the volume 'keys' (/keys/fleet.key, mode 0600) before its roscore starts, and
# the stub and the station, which wait for the master to answer (its healthcheck), read it.
# No top-level 'name' (Debian's docker-compose 1.29 refuses it): the project name is given
# with -p. scripts/docker-compose-check.sh runs it until the formation has held (README,
# "Docker"). Checked by test/unit/test_deploy_files.py.

x-airground: &airground
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: airground_formation:latest
  stop_signal: SIGINT
  volumes:
    - keys:/keys

services:
  master:
    <<: *airground
    command:
      - bash
      - -c
      - >-
        source scripts/env.sh &&
        python -m airground_formation keygen --out /keys/fleet.key --force &&
        exec roscore
    environment:
      ROS_MASTER_URI: http://master:11311
      ROS_HOSTNAME: master
    expose:
      - "11311"
    healthcheck:
      # the master answers: its roscore runs, so this run's key is written
      test: [CMD, .venv/bin/python, -c, "import xmlrpc.client as x; x.ServerProxy('http://master:11311').getPid('/healthcheck')"]
      interval: 2s
      timeout: 5s
      retries: 60

  stub:
    <<: *airground
    command:
      - .venv/bin/python
      - -m
      - airground_formation
      - stub
      - --scenario
      - ${SCENARIO:-exp_triangle_top}
      - --host
      - 0.0.0.0
      - --command-port
      - "7410"
      - --mocap-host
      - station
      - --mocap-port
      - "7411"
      - --log-level
      - INFO
      - --key-file
      - /keys/fleet.key
    environment:
      ROS_MASTER_URI: http://master:11311
      ROS_HOSTNAME: stub
    expose:
      - "7410/tcp"
      - "1510/udp"
    depends_on:
      master:
        condition: service_healthy

  station:
    <<: *airground
    command:
      - bash
      - -c
      - >-
        source scripts/env.sh &&
        exec roslaunch --wait airground_formation lab.launch
        scenario:=${SCENARIO:-exp_triangle_top}
        drone_peer:=stub:7410 g1_peer:=stub:7410 g2_peer:=stub:7410
        mocap_bind:=0.0.0.0 mocap_port:=7411
        natnet_server:=stub multicast_group:=unicast
        key_file:=/keys/fleet.key
    environment:
      ROS_MASTER_URI: http://master:11311
      ROS_HOSTNAME: station
    expose:
      - "7411/udp"
      - "1511/udp"
    depends_on:
      master:
        condition: service_healthy
      stub:
        condition: service_started

volumes:
  keys: {}
