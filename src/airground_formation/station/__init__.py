"""The ground station without ROS: what each node does between its topics, and its sockets.

* :mod:`.tracking`     pose intake: stamps, the pose filter, velocity estimation
* :mod:`.relay`        the mocap relay's per-datagram logic
* :mod:`.drone_control`   the drone controller's logic (the law, the hover, the gated start)
* :mod:`.ground_control`  the ground controllers' logic (the law with the APF, the guard)
* :mod:`.schedule`     when a controller steps (its ``~trigger``)
* :mod:`.monitor`      the formation monitor's logic
* :mod:`.links`        the socket ends: the mocap receiver and the robots' TCP links
* :mod:`.protocol`     the wire protocol of docs/protocol.md
* :mod:`.frame_server` the command link's TCP server end, under the stub and the robots' end
* :mod:`.signing`      the command links' keys, signatures and replay checks
* :mod:`.natnet_client`  the relay's NatNet client: Motive's stream in, poses out

Imports rule: ``core``, ``synthesis``, ``natnet``, ``errors``, ``validation``; NumPy and the standard
library. Never rospy (the ROS layer, :mod:`airground_formation.ros`, wires these to
topics), and nothing of the study, stub, analysis, ros or cli layers.
"""
