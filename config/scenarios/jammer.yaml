# Fig. 12: the Triangle Right experiment with a fourth robot, the jammer, driven by a
# person (teleop_keyboard or teleop_joy on /jammer/cmd_vel; launch with jammer:=true),
# or by the path below (launch with jammer:=true jammer_script:=true): close to G2,
# away while the formation re-forms, round above the fleet, then close to G1.
name: jammer
description: dynamic obstacle driven by a person (Section 5, Fig. 12)
duration: 120.0
epsilon: 0.20
drone: {start: [-1.0, -1.0], desired: [0.0, 0.5]}
g1: {start: [0.8, -1.2, 3.1416]}
g2: {start: [-0.8, -1.2, 0.0]}
delta_a1: [0.0, -1.0]
delta_12: [1.0, 0.0]
obstacles: []
jammer:
  start: [2.0, 0.5, 3.1416]
  path:                                           # s from the start of the run
    - {at: 15.0, approach: g2, distance: 0.45}    # chase G2, 0.45 m short of its centre
    - {at: 25.0, goal: [2.0, 1.3]}                # leave: the formation re-forms
    - {at: 40.0, goal: [-0.3, 1.3]}               # round, 1.8 m above the ground robots
    - {at: 48.0, approach: g1, distance: 0.45}    # chase G1
    - {at: 58.0, goal: [-0.3, 1.3]}               # leave again and stop
gains: gains_experiment.yaml
