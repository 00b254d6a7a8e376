# Triangle Right (Section 5, Fig. 10c): the experiments' obstacle-free runs, with the experimental gains (38)-(40)
# and eps = 0.20 m. The ground robots start on the sides opposite to their goals
# ("the desired final positions are inverted w.r.t. the initial positions").
name: exp_triangle_right
description: Triangle Right (Section 5, Fig. 10c)
duration: 40.0
epsilon: 0.20
drone: {start: [-1.0, -1.0], desired: [0.0, 0.5]}
g1: {start: [0.8, -1.2, 3.1416]}
g2: {start: [-0.8, -1.2, 0.0]}
delta_a1: [0.0, -1.0]
delta_12: [1.0, 0.0]
obstacles: []
gains: gains_experiment.yaml
