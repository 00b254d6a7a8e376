"""The offline study of Section 4 (what the paper ran in Simulink).

* :mod:`.scenario`      scenario files: starts, formation, obstacles, epsilon
* :mod:`.simulation`    the closed-loop simulator and Monte Carlo batches (design.md section 3)
* :mod:`.results`       the figures of a run and of a batch (t-bar, collisions, summary)
* :mod:`.reproduction`  the study as users run it and the reproduction table
* :mod:`.safety`        Monte Carlo of the collision guard (docs/safety.md)
* :mod:`.bags`          ROS 1 bags of simulated runs (rosbags, no ROS needed)
* :mod:`.figures`       figures (poles, trajectories)

Imports rule: ``core``, ``synthesis``, ``jammer``, ``errors``, ``validation``; NumPy,
SciPy, PyYAML, matplotlib, rosbags. Never rospy, and nothing of the station, stub,
analysis, ros or cli layers.
"""
