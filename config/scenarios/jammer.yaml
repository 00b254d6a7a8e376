# Fig. 12: the Triangle Right experiment with a fourth robot, the jammer, driven by a
# person (teleop_keyboard or teleop_joy on /jammer/cmd_vel; launch with jammer:=true).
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
jammer: {start: [2.0, 0.5, 3.1416]}
gains: gains_experiment.yaml
