"""The bag analysis, without ROS: formation errors, t-bar, collisions, distances.

* :mod:`.bagfile`       a streaming ROS 1 bag reader for PoseStamped, with damage recovery
* :mod:`.bag_analysis`  the analysis of one bag (the same core functions as the nodes)
* :mod:`.guard_time`    how long the collision guard acted (the /<role>/guard topics)

Imports rule: ``core``, ``study`` (scenarios), ``synthesis``, ``errors``, ``validation``;
NumPy, lz4, rosbags (guard_time). Never rospy, and nothing of the station, stub, live, ros or cli layers.
"""
