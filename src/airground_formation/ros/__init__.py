"""The ROS layer: one module per node, each a ``main()`` that wires rospy to the library.

Each node module's ``main()`` reads its parameters (:mod:`.params`), makes its topics and
timers, and calls into the ROS-free layers below (at most 60 lines: test_node_mains.py);
the executables in ``nodes/`` call these ``main()``. Shared by the nodes:

* :mod:`.params`           the parameter readers (a bad value ends the node naming it)
* :mod:`.wiring`           the fatal end, guarded timers, stamps and poses, pose topics
* :mod:`.start_stop`       the start gate, the readiness report, the emergency stop call
* :mod:`.controller_loop`  the controller nodes' loop (schedule, timing, ControlStep)
* :mod:`.subscriptions`    subscriptions that connect again when rospy lost a publisher

Imports rule: the only layer that imports rospy, the ROS message packages and the
generated :mod:`airground_formation.msg`; it may import ``core``, ``synthesis``,
``jammer``, ``study``, ``station``, ``natnet`` and ``robot`` (test_layers.py), never ``cli``,
``stub``, ``analysis`` or ``live``.
"""
