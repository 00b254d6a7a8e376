# Override of docker/compose.yaml for a check that ends by itself: the station starts the
# formation as soon as every agent is ready (auto_start) and its launch ends once the
# formation has held HOLD_TIME seconds (default 5), the monitor printing "formation held for
# ... s" in the station's log.
#   docker compose -f docker/compose.yaml -f docker/compose.held.yaml up \
#     --abort-on-container-exit --exit-code-from station
# (scripts/docker-compose-check.sh does this and checks the log.) Checked by
# test/unit/test_deploy_files.py.
services:
  station:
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
        auto_start:=true hold_time:=${HOLD_TIME:-5}
