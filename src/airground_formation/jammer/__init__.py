"""The obstacle robot: teleop key and joystick maps and the scripted jammer (Section 5).

* :mod:`.teleop`  keyboard and joystick to (v, omega), as teleop_twist_keyboard
* :mod:`.script`  the scripted jammer's legs and its point-R steering law (2)

Imports rule: ``core``, ``errors``, ``validation`` and the standard library; never rospy.
"""
