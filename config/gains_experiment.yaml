# Gains config of Section 5 (experiments) of the paper.
dt: 0.02                       # s
R: 0.18                        # m
g: 9.81                        # m/s^2
# (35) as corrected in design.md: z'_A = [e_Ay + alpha de_Ay, e_Ax + alpha de_Ax],
# so that K'_A = diag(-k, k) is the PD law (34) with K_D = alpha K_P.
drone_measurement: z_A_prime
alpha: 1.222
# Weights (37).
Q_e: {diag: [971.10, 971.10, 1000.0, 1000.0, 35.0, 35.0, 40.0, 40.0]}
Q_u: {diag: [0.01, 0.01, 0.08, 0.08, 0.08, 0.08]}
# The gains the paper obtained, (38)-(40).
published:
  K_A: [[-0.1258, 0.0], [0.0, 0.1258]]
  K_1: [[-7.8261, 0.0], [0.0, -7.8261]]
  K_2: [[-8.2934, 0.0], [0.0, -8.2934]]
synthesis:
  cost_tolerance: 1.0e-5
  decay_margin: 1.0e-3
  decay_tolerance: 1.0e-4
  solver: CLARABEL
