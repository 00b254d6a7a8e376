"""The bag analysis, without ROS: formation errors, t-bar, collisions, distances.

* :mod:`.bagfile`       a streaming ROS 1 bag reader for PoseStamped, with damage recovery
* :mod:`.bag_analysis`  the analysis of one bag (the same core functions as the nodes)

Imports rule: ``core``, ``study`` (scenarios), ``synthesis``, ``errors``, ``validation``;
NumPy, lz4. Never rospy, and nothing of the station, stub, ros or cli layers.
"""
