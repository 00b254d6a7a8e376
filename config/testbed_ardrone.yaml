# The Section 5 testbed for the offline study (study/testbed.py, beyond the paper):
# the drone's inner attitude loop as a first-order lag, the link's delay on every
# agent's command and the mocap's position noise. Applied by
#   python -m airground_formation simulate --scenario exp_triangle_top --testbed config/testbed_ardrone.yaml
# Written by 'python -m airground_formation reproduce --fit-testbed FILE': a grid
# search over tau 0..0.8 s and the delay 0..15 samples of 0.02 s, the mocap noise held,
# the pair with the least largest relative t-bar error over exp_triangle_top, exp_line_segment, exp_triangle_right.
# Largest error 11.7 %; t-bar 9.96, 10.30, 9.96 (paper 8.92, 10.04, 10.34).
name: ardrone_wifi
description: AR.Drone 2.0 under FL-AIR and two JetBots over WiFi, Optitrack (fitted to Section 5)
attitude_tau: 0.55
link_delay: 0.14
mocap_noise: 0.0002
fit: {max_relative_error: 0.1166}
