# Fig. 6c / 7c / 8c: a right triangle, G1 straight below the drone and G2 to the right
# of G1. The ground robots start on the wrong sides (G2 left of G1), so they have to
# swap: without APF they collide, with APF G2 goes round G1.
name: triangle_right
description: Triangle Right (Section 4, Figs. 6c-8c)
duration: 120.0
epsilon: 0.10
drone: {start: [-2.0, -2.5], desired: [0.0, 1.0]}
g1: {start: [0.8, -1.5, 1.5708]}
g2: {start: [-0.8, -1.5, 3.1416]}
delta_a1: [0.0, -1.0]
delta_12: [1.0, 0.0]
obstacles: []
gains: gains_simulation.yaml
