"""Live runs of the graph: ``roslaunch`` of sim.launch with the stub, recorded and read back.

* :mod:`.runs`  one recorded launch of a scenario (its own master and ports), a campaign of
  them, and what their bags say (t-bar from the supervisor's start, the monitor's t-bar,
  collisions, the smallest G1-G2 distance)

roslaunch is a subprocess: nothing here imports a ROS package. This is not bag analysis
(:mod:`airground_formation.analysis` reads the bags; this layer launches what makes them).

Imports rule: ``study`` (scenarios, the bags' message types), ``analysis`` (the bag
analysis), ``errors``, ``validation`` and ``ports``; rosbags and the standard library.
Never rospy, and nothing of the station, stub, ros or cli layers.
"""
