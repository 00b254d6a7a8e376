"""The teleop_joy node: the jammer driven from a joystick (sensor_msgs/Joy)."""


import rospy
from geometry_msgs.msg import Twist

from airground_formation.ros import params
from airground_formation.ros.start_stop import fleet_stop
from airground_formation.ros.wiring import fatal


def main() -> None:
    """The jammer from a joystick: sensor_msgs/Joy in (the joy driver), Twist out while the
    enable (dead-man) button is held, one zero Twist when it is released; ~stop_button (1) calls /formation/stop."""
    from sensor_msgs.msg import Joy

    from airground_formation.jammer.teleop import JoyTeleop
    rospy.init_node("teleop_joy")
    try:
        core = JoyTeleop(enable_button=params.index("enable_button", 0),
                         axis_linear=params.index("axis_linear", 1),
                         axis_angular=params.index("axis_angular", 0),
                         scale_linear=params.number("scale_linear", 0.5),
                         scale_angular=params.number("scale_angular", 0.5),
                         stop_button=params.index("stop_button", 1))
    except ValueError as exc:
        fatal("teleop_joy", exc)
    pub = rospy.Publisher(params.param("topic", "/jammer/cmd_vel"), Twist, queue_size=1)

    def on_joy(msg):
        cmd = core.joy(msg.axes, msg.buttons)
        if core.fleet_stop:
            core.fleet_stop = False
            fleet_stop("teleop_joy")
        if cmd is not None:
            out = Twist()
            out.linear.x, out.angular.z = cmd
            pub.publish(out)

    rospy.Subscriber("/joy", Joy, on_joy, queue_size=1)
    rospy.spin()
