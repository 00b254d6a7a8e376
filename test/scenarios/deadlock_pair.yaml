name: deadlock_pair
description: >-
  A random start (docs/safety.md's generator, seed 2026, case 648) at which the paper's APF
  lets G1 and G2 collide and the paper's guard holds both at the limit with no safe command
  for the rest of the run; the safe mode forms it. Spacing |Delta_12| = 0.67 m. (The
  case's start delays are left out: the live graph starts every agent at once.)
duration: 60.0
epsilon: 0.10
drone: {start: [-0.568, -1.048], desired: [-0.572, -0.953]}
g1: {start: [-1.578, 0.296, 1.2]}
g2: {start: [-1.903, -2.1, -1.508]}
delta_a1: [0.222, -0.92]
delta_12: [0.654, -0.148]
obstacles: []
