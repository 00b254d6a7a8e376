# Fig. 6b / 7b / 8b: drone, G1 and G2 on one vertical line, G1 below the drone and G2
# below G1. The ground robots start side by side, G1 on the right facing left and G2 on
# the left facing up, so G2 must cut across G1's path: without APF they collide.
name: line_segment
description: Line Segment (Section 4, Figs. 6b-8b)
duration: 120.0
epsilon: 0.10
drone: {start: [-2.0, -2.5], desired: [0.0, 1.0]}
g1: {start: [0.6, -1.5, 3.1416]}
g2: {start: [-0.6, -1.5, 1.5708]}
delta_a1: [0.0, -1.0]
delta_12: [0.0, -0.9]
obstacles: []
gains: gains_simulation.yaml
