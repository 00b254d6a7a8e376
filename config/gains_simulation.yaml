# Gains config of Section 4 (simulation) of the paper.
# Model keys: the error system (14) and the measurements (16).
dt: 0.02                 # s, sampling time (14)
R: 0.18                  # m, distance of the point ahead (2)
g: 9.81                  # m/s^2
drone_measurement: z_A   # (16a): z_A = [e_Ax, e_Ay, de_Ax, de_Ay]
# LMI weights of (18): Q_e = 2e4 I_8, Q_u = blkdiag(0.01 I_2, 0.04 I_4).
Q_e: {diag: [2.0e+4, 2.0e+4, 2.0e+4, 2.0e+4, 2.0e+4, 2.0e+4, 2.0e+4, 2.0e+4]}
Q_u: {diag: [0.01, 0.01, 0.04, 0.04, 0.04, 0.04]}
# The gains the paper obtained, (29)-(31).
published:
  K_A: [[0.0, -0.0770, 0.0, -1.2440],
        [0.0770, 0.0, 1.2440, 0.0]]
  K_1: [[-9.6717, 0.0], [0.0, -9.6717]]
  K_2: [[-15.0765, 0.0], [0.0, -15.0765]]
# Options of the gain-selection rule (docs/study.md, "Which optimal gain: the selection rule").
synthesis:
  cost_tolerance: 1.0e-5   # relative slack above gamma* allowed to the chosen gain
  decay_margin: 1.0e-3     # added to the best certified decay rate rho*
  decay_tolerance: 1.0e-4  # bisection tolerance on rho*
  solver: CLARABEL
