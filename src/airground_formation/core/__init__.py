"""The control core: the paper's mathematics, ROS-free and I/O-free.

* :mod:`.models`        unicycle (1), point R ahead (2) and its FL inverse, drone (3)-(5), frames
* :mod:`.error_system`  the formation error system (6)-(16) and its discretisation
* :mod:`.control`       the control law (24) for each agent, with the APF added (26)-(28)
* :mod:`.apf`           artificial potential fields (26)-(28)
* :mod:`.guard`         collision guard on a robot's (v, omega), beyond the paper
* :mod:`.settling`      the settling time t-bar of (33)
* :mod:`.formation`     the errors of (33) on stamped poses (bag analysis and monitor)
* :mod:`.compiled`      numba compilation of the elementwise functions, on demand

Imports rule: NumPy and the standard library only (numba, optionally, and only inside
:func:`.compiled.jit`, which the offline study calls); within the package, only ``core``
itself. Nothing here reads files, sockets or ROS.
"""
