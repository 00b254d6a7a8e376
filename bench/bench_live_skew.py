"""Live start-skew measurement (issue "Safety first", item 3): launches of the real graph
(sim.launch, the stub standing in for the hardware) with each controller's process start
delayed at random, each recorded and read back from its bag.

Per launch: the shape (the three shipped shapes in turn), delay_drone, delay_g1 and
delay_g2 uniform in [0, --max-delay] s (seeded), rate --rate, record:=true, hold_time 2 s.
From the bag: the supervisor's start time (/formation/state), whether any body moved
before it (pose stamps: more than 5 mm from its first pose), the robots' first non-zero
commands (bag time, i.e. on receipt at the recorder), the smallest G1-G2 centre distance
over poses of the same mocap sample, and whether the formation held. Prints a row per
launch and a summary; --json writes them.

Usage: python bench/bench_live_skew.py [--runs 20] [--seed 0] [--rate 3] [--max-delay 2]
           [--launch-args "guard:=true"] [--json OUT.json]
Needs the catkin build (make setup) and a free TCP 7410 / UDP 7411 (one launch at a time).
"""

import argparse
import glob
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))

from airground_formation.ports import free_port  # noqa: E402

SHAPES = ("triangle_top", "line_segment", "triangle_right")
MOVED = 0.005        # m, a robot held at zero
DRONE_HOLD = 0.03    # m, the drone held by the law (24) about its start (check_start.py)
COLLISION = 0.26     # m, 2 d_Safe
CONTROL_PERIOD = 0.02


def read_bag(path):
    """(start_time, poses {body: [(stamp, x, y)]}, commands {robot: [(t, v, w)]}): the
    poses with the package's streaming reader, the rest (few messages) with rosbags."""
    from rosbags.rosbag1 import Reader
    from airground_formation.analysis.bagfile import PoseStreams
    from airground_formation.study.bags import typestore
    store = typestore()
    topics = {"/vrpn_client_node/{}/pose".format(b): b for b in ("drone", "g1", "g2")}
    poses = {b: [] for b in topics.values()}

    def on_block(topic, rows):   # columns: bag_time, stamp, x, y, ...
        poses[topics[topic]].extend((float(r[1]), float(r[2]), float(r[3])) for r in rows)

    PoseStreams(path, topics, on_block).read()
    start, cmds = None, {"g1": [], "g2": []}
    with Reader(path) as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ("/formation/state", "/g1/cmd_vel", "/g2/cmd_vel")]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            msg = store.deserialize_ros1(raw, conn.msgtype)
            if conn.topic == "/formation/state":
                if msg.state == 1 and start is None:
                    start = msg.start_time.sec + msg.start_time.nanosec * 1e-9
            else:
                cmds[conn.topic.split("/")[1]].append((t_ns * 1e-9, msg.linear.x,
                                                       msg.angular.z))
    for rows in poses.values():
        rows.sort()
    return start, poses, cmds


def evaluate(start, poses, cmds):
    moved = []
    for body, rows in poses.items():
        before = [(x, y) for s, x, y in rows if start is not None and s < start]
        limit = DRONE_HOLD if body == "drone" else MOVED
        if before and any(math.hypot(x - before[0][0], y - before[0][1]) > limit
                          for x, y in before):
            moved.append(body)
    firsts = {r: next((t for t, v, w in rows if v != 0.0 or w != 0.0), None)
              for r, rows in cmds.items()}
    g2 = {round(s, 4): (x, y) for s, x, y in poses["g2"]}
    d12 = min((math.hypot(x - g2[round(s, 4)][0], y - g2[round(s, 4)][1])
               for s, x, y in poses["g1"] if round(s, 4) in g2), default=math.inf)
    early = [r for r, t in firsts.items() if t is not None and start is not None
             and t < start - 0.1]
    spread = (abs(firsts["g1"] - firsts["g2"]) if None not in firsts.values() else None)
    return {"start": start, "moved_before_start": moved, "first_commands": firsts,
            "commanded_before_start": early, "first_command_spread": spread,
            "min_d12": d12, "collided": d12 <= COLLISION}


def run_one(k, shape, delays, rate, extra, workdir, env):
    bag_dir = os.path.join(workdir, "run{}".format(k))
    os.makedirs(bag_dir)
    port = free_port()
    env = dict(env, ROS_MASTER_URI="http://127.0.0.1:{}".format(port),
               ROS_HOME=os.path.join(bag_dir, "ros_home"))
    cmd = ["roslaunch", "-p", str(port), "airground_formation", "sim.launch",
           "scenario:=" + shape, "rate:={}".format(rate), "record:=true",
           "bag_dir:=" + bag_dir, "hold_time:=2", "duration:=110", "update_frequency:=50",
           "delay_drone:={:.3f}".format(delays[0]), "delay_g1:={:.3f}".format(delays[1]),
           "delay_g2:={:.3f}".format(delays[2])] + extra
    t0 = time.monotonic()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=400)
    wall = time.monotonic() - t0
    bags = glob.glob(os.path.join(bag_dir, "*.bag"))
    row = {"run": k, "shape": shape, "delays": [round(d, 3) for d in delays],
           "wall_s": round(wall, 1), "held": "formation held" in proc.stdout,
           "returncode": proc.returncode}
    if len(bags) != 1:
        row["error"] = "no bag ({})".format(os.listdir(bag_dir))
        return row
    row.update(evaluate(*read_bag(bags[0])))
    from airground_formation.analysis.bag_analysis import guard_active_time
    row["guard_active_s"] = guard_active_time(bags[0])
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate", type=float, default=3.0)
    parser.add_argument("--max-delay", type=float, default=2.0)
    parser.add_argument("--launch-args", default="", help="more roslaunch args, space-separated")
    parser.add_argument("--json", metavar="OUT.json")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    env = dict(os.environ)
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        # the command links signed, as make run's: sim.launch's key_file defaults to
        # AIRGROUND_KEY_FILE (a peer without a key would refuse to start)
        if not env.get("AIRGROUND_KEY_FILE"):
            from airground_formation.station.signing import write_key
            env["AIRGROUND_KEY_FILE"] = os.path.join(workdir, "links.key")
            write_key(env["AIRGROUND_KEY_FILE"])
        for k in range(args.runs):
            shape = SHAPES[k % len(SHAPES)]
            delays = [rng.uniform(0.0, args.max_delay) for _ in range(3)]
            row = run_one(k, shape, delays, args.rate, args.launch_args.split(), workdir, env)
            rows.append(row)
            print("run {:2d} {:15s} delays {} -> start {} moved-early {} first-cmd spread {} "
                  "min d12 {} guard {} s held {} ({} s)".format(
                      k, shape, row["delays"], row.get("start"), row.get("moved_before_start"),
                      row.get("first_command_spread"),
                      "{:.3f}".format(row["min_d12"]) if "min_d12" in row else "-",
                      row.get("guard_active_s"), row["held"], row["wall_s"]), flush=True)
    ok = [r for r in rows if "error" not in r]
    summary = {
        "runs": len(rows), "read": len(ok),
        "moved_before_start": sum(1 for r in ok if r["moved_before_start"]),
        "commanded_before_start": sum(1 for r in ok if r["commanded_before_start"]),
        "collided": sum(1 for r in ok if r["collided"]),
        "held": sum(1 for r in rows if r["held"]),
        "min_d12": min((r["min_d12"] for r in ok), default=None),
        "max_first_command_spread": max((r["first_command_spread"] for r in ok
                                         if r["first_command_spread"] is not None),
                                        default=None),
        "control_period": CONTROL_PERIOD,
        "guard_engaged": sum(1 for r in ok if r.get("guard_active_s")),
    }
    print("summary: " + json.dumps(summary))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"args": vars(args), "rows": rows, "summary": summary}, handle, indent=1)
    return 0 if (summary["read"] == summary["runs"] and not summary["collided"]
                 and not summary["moved_before_start"]) else 1


if __name__ == "__main__":
    sys.exit(main())
