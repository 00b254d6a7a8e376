"""The stub: the world behind the sockets, standing in for FL-AIR, the JetBots and Optitrack.

* :mod:`.world`   the drone with its inner loops, the unicycles, the mocap stream and faults
* :mod:`.server`  the command server (TCP) and the mocap sender (UDP) around the world
* :mod:`.natnet_server`  the stub playing Motive: NatNet's command port and frame stream
* :mod:`.pacing`  the clock held back while the station lags behind it
* :mod:`.build`   the stub built from its options (the ``stub`` command, the bench, the tests)

Imports rule: ``core``, ``station.protocol`` and ``natnet`` (the wires it speaks),
``station.frame_server`` (the command link's server end, shared with the robots' own),
``station.signing`` (the links' keys and signatures),
``errors``, ``validation``; NumPy and the standard library. It is not a ROS node: never rospy.
"""
