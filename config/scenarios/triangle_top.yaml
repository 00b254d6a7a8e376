# Fig. 6a / 7a / 8a: the drone at the top vertex of an isosceles triangle, G1 at the
# bottom left, G2 at the bottom right. The ground robots start on their own side,
# so their paths do not cross (no collision even without APF, as Fig. 7a shows).
name: triangle_top
description: Triangle Top (Section 4, Figs. 6a-8a)
duration: 120.0          # s
epsilon: 0.10            # m, for t-bar (33)
drone: {start: [-2.0, -2.0], desired: [0.0, 1.0]}   # frame I, m
g1: {start: [-1.5, -1.0, 0.0]}                      # x, y, heading (rad)
g2: {start: [1.5, -1.0, 0.0]}
delta_a1: [-0.5, -1.0]   # G1's point R: 0.5 m left of and 1 m below the drone
delta_12: [1.0, 0.0]     # G2's point R: 1 m right of G1's
obstacles: []
gains: gains_simulation.yaml
