"""The ROS layer: one module per node, each a ``main()`` that wires rospy to the library.

Each module reads its parameters (:mod:`.params`), makes its topics and timers, and calls
into the ROS-free layers below; the executables in ``nodes/`` call these ``main()``.

Imports rule: the only layer that imports rospy, the ROS message packages and the
generated :mod:`airground_formation.msg`; it may import every layer but ``cli``.
"""
