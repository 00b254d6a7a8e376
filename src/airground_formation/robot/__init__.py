"""The robots' end of the command link: the program that runs on a JetBot.

Imports rule: ``core``, ``station.protocol`` (the wire it speaks) and
``station.frame_server`` (the link's server end, shared with the stub), ``station.signing``
(the link's keys and signatures), ``errors``,
``validation``; NumPy and the standard library. Hardware and ROS back ends are imported
only when chosen, from outside this layer's rule (see the module that loads them).
"""
