# Fig. 11b: as cones.yaml with G1 and G2 swapped at the start; the Triangle Top experiment with three cones in front of the robots, the
# drone's goal y_A^d raised by 0.5 m as in the paper. Cones of radius 0.1 m.
name: cones_swapped
description: static cones, ground robots swapped at the start (Section 5, Fig. 11b)
duration: 40.0
epsilon: 0.20
drone: {start: [-1.0, -1.0], desired: [0.0, 1.0]}
g1: {start: [-0.8, -1.2, 0.0]}
g2: {start: [0.8, -1.2, 3.1416]}
delta_a1: [-0.5, -1.0]
delta_12: [1.0, 0.0]
obstacles: [[-0.6, -0.6], [0.0, -0.6], [0.6, -0.6]]
obstacle_radius: 0.1
gains: gains_experiment.yaml
