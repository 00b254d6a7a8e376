"""The teleop_keyboard node: the jammer driven from a keyboard on ``/jammer/cmd_vel``."""


import rospy
from geometry_msgs.msg import Twist

from airground_formation.ros import params
from airground_formation.ros.start_stop import fleet_stop
from airground_formation.ros.wiring import fatal


def main() -> None:
    """The jammer from a keyboard (teleop_twist_keyboard's layout) on /jammer/cmd_vel,
    repeated at ~repeat_rate; a released key stops it after ~key_timeout."""
    import os
    import select
    import sys
    import termios
    import tty

    from airground_formation.jammer.teleop import HELP, KeyboardTeleop
    rospy.init_node("teleop_keyboard")
    try:
        core = KeyboardTeleop(speed=params.number("speed", 0.3, positive=True), turn=params.number("turn", 0.5, positive=True),
                              max_speed=params.number("max_speed", 0.5, positive=True),
                              max_turn=params.number("max_turn", 0.5, positive=True),
                              key_timeout=params.number("key_timeout", 0.5, positive=True))
        rate = params.number("repeat_rate", 10.0, positive=True)
    except ValueError as exc:
        fatal("teleop_keyboard", exc)
    topic = params.param("topic", "/jammer/cmd_vel")
    pub = rospy.Publisher(topic, Twist, queue_size=1)
    stdin = sys.stdin
    if not stdin.isatty():
        fatal("teleop_keyboard", RuntimeError("stdin is not a terminal (run it in a terminal, "
                                               "e.g. rosrun, or launch-prefix=\"xterm -e\")"))
    saved = termios.tcgetattr(stdin)
    print(HELP, flush=True)
    period = 1.0 / rate
    try:
        tty.setraw(stdin.fileno())
        next_pub = 0.0
        while not rospy.is_shutdown():
            ready, _, _ = select.select([stdin], [], [], period / 2)
            now = rospy.get_time()
            if ready:
                # read the descriptor itself: a buffered read(1) would keep the keys that
                # arrived together in Python's buffer, where select() cannot see them
                keys = os.read(stdin.fileno(), 64).decode("latin-1")
                if "\x03" in keys:  # CTRL-C
                    break
                for key in keys:
                    status = core.key(key, now)
                    if status:
                        sys.stdout.write(status + "\r\n")
                        sys.stdout.flush()
                if core.fleet_stop:
                    core.fleet_stop = False
                    fleet_stop("teleop_keyboard")
            if now >= next_pub or ready:
                v, w = core.command(now)
                msg = Twist()
                msg.linear.x, msg.angular.z = v, w
                pub.publish(msg)
                next_pub = now + period
    finally:
        pub.publish(Twist())
        termios.tcsetattr(stdin, termios.TCSADRAIN, saved)
