"""The formation_monitor node: errors, t-bar (33), distances, collisions and rviz markers."""

import math
import threading

import rospy
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Bool
from visualization_msgs.msg import Marker, MarkerArray

from airground_formation.msg import (FormationError, ObstacleArray, ObstacleDistances)
from airground_formation.ros import params
from airground_formation.ros.start_stop import start_gate
from airground_formation.ros.subscriptions import WatchedSubscriber, watch_subscriptions
from airground_formation.ros.wiring import POSE_TOPIC, fatal, ros_time, timer, tracker_callback
from airground_formation.station.monitor import FormationMonitorCore, obstacle_distances
from airground_formation.study.figures import desired_points


def _markers(scenario, now):
    arr = MarkerArray()
    a, r1, r2 = desired_points(scenario.target)
    line = Marker()
    line.header.frame_id, line.header.stamp = "world", now
    line.ns, line.id, line.type, line.action = "desired", 0, Marker.LINE_STRIP, Marker.ADD
    line.scale.x = 0.02
    line.color.r = line.color.g = line.color.b = 0.0
    line.color.a = 1.0
    line.pose.orientation.w = 1.0
    line.points = [Point(x=p[0], y=p[1], z=0.0) for p in (a, r1, r2)]
    arr.markers.append(line)
    for i, (p, rgb) in enumerate(((a, (1, 0, 0)), (r1, (0, 0, 1)), (r2, (0, 0.6, 0)))):
        m = Marker()
        m.header.frame_id, m.header.stamp = "world", now
        m.ns, m.id, m.type, m.action = "goals", i, Marker.SPHERE, Marker.ADD
        m.pose.position.x, m.pose.position.y = p
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.12
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = 0.8
        arr.markers.append(m)
    for i, (x, y) in enumerate(scenario.obstacles):
        m = Marker()
        m.header.frame_id, m.header.stamp = "world", now
        m.ns, m.id, m.type, m.action = "obstacles", i, Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 0.1
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.2
        m.color.r, m.color.a = 1.0, 0.8
        arr.markers.append(m)
    return arr


class Monitor:
    """The monitor's topics around FormationMonitorCore: the errors at each tick, the
    distances to the obstacles, the halt (mode no_apf: a collision halts the ground
    robots), the rviz markers each second, and the end of the launch once the formation
    has held ``hold_time`` s (> 0) or after ``duration`` s (> 0)."""

    def __init__(self, core: FormationMonitorCore, scenario, lock, d_safe, halt_on_collision,
                 hold_time, duration) -> None:
        self.core, self.scenario, self.lock, self.d_safe = core, scenario, lock, d_safe
        self.halt_on_collision, self.hold_time, self.duration = (halt_on_collision,
                                                                 hold_time, duration)
        self.pub = rospy.Publisher("/formation/error", FormationError, queue_size=10)
        self.obstacles = None   # the last /obstacles message
        self.distance_pub = rospy.Publisher("/formation/obstacle_distances",
                                            ObstacleDistances, queue_size=10)
        self.halt_pub = rospy.Publisher("/formation/halt", Bool, queue_size=1, latch=True)
        self.markers = rospy.Publisher("/formation/markers", MarkerArray, queue_size=1,
                                       latch=True)
        self.state = {"start": None, "collisions": 0, "reported": False, "last_markers": -1e9}

    def subscribe(self):
        """The poses, /obstacles and the supervisor's state, watched."""
        watched = []   # connected again should rospy lose a publisher (watch_subscriptions)
        for body in ("drone", "g1", "g2"):
            # every pose is a sample of t-bar (as in the bag): a queue for seconds of poses,
            # so that a busy moment delays the monitor's samples instead of dropping them
            watched.append(WatchedSubscriber(POSE_TOPIC.format(body), PoseStamped,
                                             tracker_callback(self.core.bodies[body],
                                                              self.lock),
                                             queue_size=1000))
        watched.append(WatchedSubscriber("/obstacles", ObstacleArray, self.on_obstacles,
                                         queue_size=1))
        start_gate(self.lock, self.on_state, watched=watched)
        watch_subscriptions(watched)

    def on_obstacles(self, msg):
        self.obstacles = msg

    def on_state(self, gate):
        if gate.start_time is not None:
            self.core.engage(gate.start_time)   # t = 0 of t-bar: the supervisor's start time

    def publish_distances(self, sample, stamp):
        """From the same poses as the errors; a dynamic obstacle (the jammer) of an
        /obstacles message older than 0.5 s is left out, the static cones stay."""
        seen = self.obstacles
        if seen is None:
            return
        fresh = sample.stamp - seen.header.stamp.to_sec() <= 0.5
        kept = [(p, r) for p, r, d in zip(seen.positions, seen.radii, seen.dynamic)
                if fresh or not d]
        if not kept:
            return
        table = obstacle_distances(sample.centres, [(p.x, p.y, r) for p, r in kept],
                                   self.d_safe)
        msg = ObstacleDistances()
        msg.header.stamp, msg.header.frame_id = stamp, "world"
        msg.robots = list(table.robots)
        msg.obstacles, msg.radii = [p for p, _ in kept], [r for _, r in kept]
        msg.distances = [d for row in table.distances for d in row]
        msg.min_clearance = table.min_clearance
        self.distance_pub.publish(msg)

    def finish(self, reason):
        if not self.state["reported"]:
            self.state["reported"] = True
            rospy.loginfo("formation_monitor: %s; collisions %d", reason, self.core.collisions)
            rospy.signal_shutdown(reason)

    def publish_sample(self, sample, now):
        """The errors, the distances, the halt and the hold's end of one sample."""
        state = self.state
        msg = FormationError()
        msg.header.stamp = ros_time(now)
        msg.header.frame_id = "world"
        (msg.e_ax, msg.e_ay, msg.e_da1x, msg.e_da1y, msg.e_d12x, msg.e_d12y) = sample.errors
        msg.center_distance_12 = sample.center_distance_12
        msg.collision = sample.collision
        msg.t_bar = math.nan if sample.t_bar is None else sample.t_bar
        msg.held_for = sample.held_for
        self.pub.publish(msg)
        self.publish_distances(sample, msg.header.stamp)
        if sample.collision and self.halt_on_collision and not state.get("halted"):
            state["halted"] = True
            rospy.logwarn("formation_monitor: collision at %.2f s: halting the ground robots "
                          "(mode no_apf)", now)
            self.halt_pub.publish(Bool(data=True))
        if self.hold_time > 0 and sample.held_for >= self.hold_time:
            self.finish("formation held for {:.1f} s, t_bar {:.2f} s".format(sample.held_for,
                                                                             sample.t_bar))

    def tick(self, _event):
        state = self.state
        now = rospy.get_time()
        with self.lock:
            sample = self.core.sample(now)
        if state["start"] is None and sample is not None:
            state["start"] = now
        if sample is not None:
            self.publish_sample(sample, now)
        if now - state["last_markers"] >= 1.0 or now < state["last_markers"]:
            state["last_markers"] = now
            self.markers.publish(_markers(self.scenario, rospy.Time.now()))
        if (self.duration > 0 and state["start"] is not None
                and now - state["start"] >= self.duration):
            self.finish("duration of {:.1f} s reached".format(self.duration))


def main() -> None:
    """The six errors, distances, collisions and t-bar as it evolves on /formation/error;
    each ground robot's distance to each obstacle of /obstacles on
    /formation/obstacle_distances; rviz markers on /formation/markers. t = 0 of t-bar is the
    supervisor's start time (/formation/state), or with ~replay true the first pose's
    stamp (a bag played by replay.launch). The errors are formed at every drone pose and
    t-bar is timed by the poses' stamps, as `analyze` does on the bag. With ~hold_time > 0 it ends the launch (when the
    launch marks it required) once the formation has held that long, and with ~duration > 0
    after that many seconds."""
    rospy.init_node("formation_monitor")
    try:
        scenario, gains = params.scenario_and_gains()
    except Exception as exc:
        fatal("formation_monitor", exc)
    epsilon = params.number("epsilon", scenario.epsilon, positive=True)
    d_safe = params.number("d_safe", 0.13, positive=True)
    # ~replay true (replay.launch): no supervisor, so t = 0 of t-bar is the first pose's
    # stamp, as `analyze` counts on the bag. t-bar is always timed by the poses' stamps.
    replay = bool(params.param("replay", False))
    core = FormationMonitorCore(scenario.target, gains.model.r, epsilon, d_safe=d_safe,
                                pose_limits=params.pose_limits(),
                                max_gap=params.number("max_gap", 0.5, positive=True),
                                wait_for_start=not replay)
    halt_on_collision = params.choice("mode", "ideal", ("ideal", "no_apf")) == "no_apf"
    hold_time = params.number("hold_time", 0.0, nonnegative=True)
    duration = params.number("duration", 0.0, nonnegative=True)
    monitor = Monitor(core, scenario, threading.Lock(), d_safe, halt_on_collision, hold_time,
                      duration)
    monitor.subscribe()
    timer(gains.model.dt, monitor.tick)
    rospy.spin()
