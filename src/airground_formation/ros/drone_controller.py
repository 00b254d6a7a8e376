"""The drone_controller node: u_A = K_A z_A (24) at 1/dT on ``/drone/cmd_attitude``.

With a gains file that carries K_I (``gains --integral``; ``~gains``, sim.launch's
``gains:=FILE``), the PI law u_A = K_A z_A + K_I z_I of the offline study, clipped to
``~tilt_limit`` (rad, default 0.35, the inner loop's) with anti-windup; its integrals
restart at each start and emergency stop (DroneControllerCore).

Before the supervisor's start, and after an emergency stop, the same law holds the
drone where it was (its start position; where the stop found it): a hover that brakes.

``~trigger``: ``timer`` (default) steps at each tick of the 1/dT timer, with the newest
pose; ``pose`` steps on the first pose at or after each period boundary, the timer its
watchdog (station.schedule.StepSchedule; docs/protocol.md, "The loop's latency").
``~publish_steps`` (default false): a ControlStep per step on ``/drone/control_step``
(the pose stamp it used, the command, the law's compute time).
"""

import threading

import rospy

from airground_formation.msg import AttitudeCommand
from airground_formation.ros import params
from airground_formation.ros.controller_loop import ControllerAgent, ControllerLoop
from airground_formation.ros.start_stop import start_gate
from airground_formation.ros.wiring import POSE_TOPIC, fatal
from airground_formation.station.drone_control import GatedDroneController


class DroneAgent(ControllerAgent):
    """The drone's part of the loop: GatedDroneController's step, an AttitudeCommand."""

    def __init__(self, ctl: GatedDroneController, gate, pub) -> None:
        self.ctl, self.gate, self.pub = ctl, gate, pub

    def inputs_ready(self, now):
        return not self.ctl.drone.stale(now)

    def step(self, now):
        phi, theta, ok = self.ctl.step(now, self.gate)
        return (phi, theta), ok

    def status(self, now):
        return self.ctl.active(now, self.gate).hold

    def samples(self):
        used = self.ctl.drone.last
        return used, used

    def publish(self, command, ok, hold, now):
        if not ok:
            rospy.logwarn_throttle(2.0, "drone_controller: drone pose stale, %s",
                                   "braking to a stop" if hold == "brake" else "holding level")
        msg = AttitudeCommand()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "flair"
        msg.roll, msg.pitch = command
        self.pub.publish(msg)
        return ok


def controller():
    """(GatedDroneController, dt) from ~scenario, ~gains, ~tilt_limit and the pose limits."""
    try:
        scenario, gains = params.scenario_and_gains()
    except Exception as exc:  # a config error: say it and stop
        fatal("drone_controller", exc)
    tilt_limit = None
    if gains.has_integral:
        tilt_limit = params.number("tilt_limit", 0.35, positive=True)
        rospy.loginfo("drone_controller: PI law, K_I = %s, tilt limit %.3f rad",
                      gains.integral_gain.tolist(), tilt_limit)
    return GatedDroneController(gains, scenario.target, params.pose_limits(),
                                tilt_limit=tilt_limit), gains.model.dt


def main() -> None:
    """u_A = K_A z_A at 1/dt on /drone/cmd_attitude; when the pose is stale, a hover
    (braking to zero velocity, then level: DroneControllerCore)."""
    rospy.init_node("drone_controller")
    ctl, dt = controller()
    lock = threading.Lock()
    # queue 10: every subscriber (the bridge, a recorder, rostopic) gets every command
    pub = rospy.Publisher("/drone/cmd_attitude", AttitudeCommand, queue_size=10)
    loop = ControllerLoop("drone", dt, lock)   # ~trigger, ~publish_steps
    watched = []   # connected again should rospy lose a publisher (watch_subscriptions)
    gate = start_gate(lock, lambda _gate: ctl.state_changed(), watched=watched)
    pose_topic = params.param("pose_topic", POSE_TOPIC.format("drone"))
    loop.start(DroneAgent(ctl, gate, pub), gate, [(pose_topic, ctl.drone, 10)], watched)
    rospy.spin()
