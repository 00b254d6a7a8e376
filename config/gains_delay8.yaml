# airground_formation gains file: K = diag(K_A, K_1, K_2) of (24),
# u_A = K_A z_A, u_1 = K_1 z_1, u_2 = K_2 z_2. Load it with 'simulate --gains'.
dt: 0.02
R: 0.18
g: 9.81
drone_measurement: z_A
K_A:
- [0.0, -0.09693217642539022, 0.0, -0.19288387735681284]
- [0.09693217535553411, 0.0, 0.19288391251784853, 0.0]
K_1:
- [-0.9055552554749858, 0.0]
- [0.0, -0.9055552825217413]
K_2:
- [-0.9055552546261871, 0.0]
- [0.0, -0.9055552578644271]
report: {source: 'synthesised, delay 8', config: gains_simulation.yaml, gamma: 40008.203551153834,
  gamma_optimal: 40008.00351114171, spectral_radius: 0.9818888949074762, delay_steps: 8,
  delay_margin_steps: 33, first_unstable_delay_steps: 34, certified_decay: 0.9854258485414001,
  gamma_delay: 40008.00351114171}
