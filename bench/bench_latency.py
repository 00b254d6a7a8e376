"""The live loop's latency (issue 16, item 1): the real graph of sim.launch (mocap relay,
controllers, bridge, supervisor, monitor) over real sockets on 127.0.0.1, with the stub
standing for the hardware run inside this process so that it can log, on its own wall
clock (time.time()), the sending of each mocap frame and the arrival of each command.

Each controller publishes a ControlStep per step (``publish_steps:=true``): the capture
stamp of the poses it used, the command it published, the wall time of the step and the
compute time of the library call (time.perf_counter around it). rosbag records them. A
command that reaches the stub is matched to its step by its exact float64 values (ROS
float64 and the protocol's f64 carry them unchanged) and order: among the next WINDOW
steps of its body after the last matched one, the one with the same values; an arrival
whose values fit more than one of them (zeros before the start, clipped commands) is
dropped as ambiguous. Per matched command, with the mocap frame of the step's own-pose
stamp:

* processing latency: from the frame's sending by the stub (its arrival at the relay, a
  loopback datagram later) to the arrival at the stub of the first command computed from
  it (frames no step used have none);
* pose age: from the frame's capture instant (the stub's clock, mapped to wall time) to
  the arrival of the command that used it (the older of the step's own and reference
  poses for G1 and G2);
* the controllers' timer periods (wall time between steps), each node's compute time per
  step and each process's CPU share (utime + stime of /proc/<pid>/stat over a phase).

Two phases per launch: unloaded, then with a busy-loop subprocess pinned to CPU 0 (it
dies on every exit path: SIGTERM unwinds as CTRL-C). Beside them, in the same run and on
the same master, a plain rospy two-hop relay (bench/rospy_two_hop.py, publisher -> relay
-> subscriber at 120 Hz) measures what rospy itself costs: the anchor. By default a
second launch measures the controllers' event-driven trigger (``trigger:=pose``: a step
on the first pose at or after each period boundary, the timer a watchdog) the same way.

Targets: processing median < 2 ms and p99 < 10 ms, pose age p99 < 20 ms (one control
period), controller step p99 < 1 ms. The verdicts are printed; a missed target does not
fail the bench (exit 0 when it ran; 1 when it could not measure, e.g. too few commands;
``--strict``: 1 on a missed target too, the other benches' convention).
The last line printed is one JSON object (the shipped default, trigger timer, at the top
level; the pose trigger's figures under "pose_trigger").

The command links are signed as make run's (docs/protocol.md, "Signed frames"): with
``--key-file FILE``, or a key the bench makes in its work folder; ``--unsigned`` measures
them without signing (the stub and the bridge then run as with ``--insecure``).

Usage: python bench/bench_latency.py [--commands 1200] [--rate 1] [--triggers timer,pose]
           [--no-hog] [--no-anchor] [--scenario triangle_top] [--json OUT.json]
           [--key-file FILE | --unsigned]
Needs the catkin build (make setup); every port (master, stub, NatNet) is a free one.
"""

import argparse
import bisect
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(ROOT, "src"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from airground_formation.ports import free_port  # noqa: E402
from bench_stress import Hog  # noqa: E402  (a busy loop pinned to CPU 0, killed on every way out)

BODIES = ("drone", "g1", "g2")
CONTROL_PERIOD = 0.02       # s, the controllers' dt
WINDOW = 10                 # steps searched ahead of the last match
OTHERS_WARNING = 20.0       # % of a core taken by other processes: a contaminated phase
STAMP_TOLERANCE = 1e-5      # s: a step's pose stamp (ROS ns) is the frame's (f64)
TARGETS = {                 # key: (limit in ms, what)
    "processing_median_ms": (2.0, "processing latency median"),
    "processing_p99_ms": (10.0, "processing latency p99"),
    "pose_age_p99_ms": (20.0, "pose age p99 (one control period)"),
    "step_p99_ms": (1.0, "controller step compute p99"),
}


# --- pure functions (test/unit/test_bench_latency.py) ------------------------------------
def percentile(values, q):
    """The q-th percentile (0..100) of ``values``, linear between order statistics (NumPy's
    default); None for no values."""
    xs = sorted(values)
    if not xs:
        return None
    pos = (len(xs) - 1) * q / 100.0
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def summary_ms(values, qs=(50, 99)):
    """{"n", "p<q>"...} of ``values`` (s) in ms, rounded to µs."""
    out = {"n": len(values)}
    for q in qs:
        p = percentile(values, q)
        out["p{:g}".format(q)] = None if p is None else round(1e3 * p, 3)
    if values:
        out["max"] = round(1e3 * max(values), 3)
    return out


def runs(values):
    """[(start, length)] of the runs of equal consecutive ``values``."""
    out = []
    for i, v in enumerate(values):
        if out and values[out[-1][0]] == v:
            out[-1] = (out[-1][0], out[-1][1] + 1)
        else:
            out.append((i, 1))
    return out


def match_commands(steps, arrivals, window=WINDOW):
    """Pair each command arrival with the step that computed it.

    ``steps``: the body's steps in publishing order, each (values, ...) with values a
    tuple of floats; ``arrivals``: the commands in arrival order, each (values, ...).
    Returns (pairs [(step index, arrival index)], counts {"matched", "ambiguous",
    "unmatched"}).

    Equal consecutive values (zeros before the start, a clipped command held) form runs,
    on both sides. A run of arrivals goes with the first run of steps of the same values
    after the last matched one (within ``window`` runs of it, or anywhere after it when
    nothing has matched yet or the last arrival found none: a resynchronisation); the
    two are paired one to one, in order, when they are equally long, else (a command
    lost on the way, or the runs of two different steps that came out equal) all of the
    run's arrivals are dropped as ambiguous. An arrival whose values no later step has is
    unmatched."""
    svals = [tuple(s[0]) for s in steps]
    avals = [tuple(a[0]) for a in arrivals]
    sruns = runs(svals)
    where = {}   # values -> indices of the step runs that have them
    for r, (start, _) in enumerate(sruns):
        where.setdefault(svals[start], []).append(r)
    pairs, counts = [], {"matched": 0, "ambiguous": 0, "unmatched": 0}
    last, lost = -1, True   # the last step run used; whether to resynchronise
    for start, length in runs(avals):
        cands = [r for r in where.get(avals[start], []) if r > last]
        if not cands or (not lost and cands[0] - last > window):
            counts["unmatched"] += length
            lost = True
            continue
        r = cands[0]
        s_start, s_length = sruns[r]
        last, lost = r, False
        if s_length != length:
            counts["ambiguous"] += length
            continue
        counts["matched"] += length
        pairs.extend((s_start + k, start + k) for k in range(length))
    return pairs, counts


def nearest(sorted_keys, x, tolerance=STAMP_TOLERANCE):
    """Index of the key of ``sorted_keys`` nearest to ``x`` within ``tolerance``, or None."""
    k = bisect.bisect_left(sorted_keys, x)
    best = None
    for j in (k - 1, k):
        if 0 <= j < len(sorted_keys) and abs(sorted_keys[j] - x) <= tolerance:
            if best is None or abs(sorted_keys[j] - x) < abs(sorted_keys[best] - x):
                best = j
    return best


def latencies(steps, arrivals, frames, capture_wall):
    """Per-command figures of one body from its matched commands.

    ``steps``: [(values, own_stamp, ref_stamp, step_wall)]; ``arrivals``: [(values,
    wall)]; ``frames``: sorted [(stamp, send_wall)] of the mocap frames;
    ``capture_wall(stamp)``: the wall time of a capture instant. Returns a dict of lists
    (s): processing (one per frame: its first command), pose_age (one per command; the
    older input), relay_to_step (frame sent -> step began), step_to_arrival, and counts."""
    pairs, counts = match_commands(steps, arrivals)
    keys = [f[0] for f in frames]
    first = {}   # frame index -> earliest arrival wall
    out = {"pose_age": [], "pose_age_from_send": [], "relay_to_step": [],
           "step_to_arrival": [], "counts": counts}
    missing = 0
    for j, i in pairs:
        _, own, ref, step_wall = steps[j]
        wall = arrivals[i][1]
        f = nearest(keys, own)
        if f is None:
            missing += 1
            continue
        oldest = min(own, ref) if ref > 0 else own
        out["pose_age"].append(wall - capture_wall(oldest))
        g = nearest(keys, oldest)
        out["pose_age_from_send"].append(wall - frames[g if g is not None else f][1])
        out["relay_to_step"].append(step_wall - frames[f][1])
        out["step_to_arrival"].append(wall - step_wall)
        if f not in first or wall < first[f]:
            first[f] = wall
    out["processing"] = [wall - frames[f][1] for f, wall in sorted(first.items())]
    counts["no_frame"] = missing
    counts["frames_used"] = len(first)
    return out


def cpu_seconds(pid):
    """utime + stime of a process, s (None when it has gone)."""
    try:
        with open("/proc/{}/stat".format(pid), encoding="ascii") as handle:
            fields = handle.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def machine_busy():
    """CPU seconds the whole machine has been busy (all cores; /proc/stat)."""
    with open("/proc/stat", encoding="ascii") as handle:
        fields = [int(x) for x in handle.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def own_cpu_seconds():
    """{pid: CPU s} of this process and all its descendants (the graph, the anchor, the
    recorder, the hog)."""
    pids = [os.getpid()] + list(descendants(os.getpid()))
    return {p: c for p, c in ((p, cpu_seconds(p)) for p in pids) if c is not None}


def others_percent(busy0, busy1, own0, own1, wall):
    """The CPU share (% of one core) that processes other than this bench's took over a
    phase: the machine's busy time less the bench's own (processes alive at both ends)."""
    own = sum(own1[p] - own0[p] for p in own1 if p in own0)
    return round(100.0 * max(0.0, (busy1 - busy0) - own) / wall, 1)


# --- processes ---------------------------------------------------------------------------
def log(text):
    print("[bench_latency] " + text, file=sys.stderr, flush=True)


def descendants(root):
    """{pid: cmdline} of the processes below ``root`` (from /proc)."""
    parents = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open("/proc/{}/stat".format(name), encoding="ascii") as handle:
                ppid = int(handle.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        parents.setdefault(ppid, []).append(int(name))
    out, todo = {}, [root]
    while todo:
        pid = todo.pop()
        for child in parents.get(pid, []):
            try:
                with open("/proc/{}/cmdline".format(child), "rb") as handle:
                    out[child] = handle.read().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            todo.append(child)
    return out


def node_pids(roslaunch_pid):
    """{node name: pid} of the graph's nodes (their __name:= argument)."""
    out = {}
    for pid, cmd in descendants(roslaunch_pid).items():
        words = cmd.split()
        if not words or os.path.basename(words[0]) in ("bash", "sh"):
            continue   # a launch-prefix shell around a node
        if "rosmaster" in cmd:
            out["rosmaster"] = pid
        for word in words:
            if word.startswith("__name:="):
                out.setdefault(word.split(":=", 1)[1], pid)
    return out


class Group:
    """Child processes in their own sessions, each ended by its id (SIGINT, then KILL)."""

    def __init__(self):
        self.procs = []

    def start(self, cmd, env, log_path):
        handle = open(log_path, "w", encoding="utf-8")
        proc = subprocess.Popen(cmd, env=env, stdout=handle, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs.append((proc, handle))
        return proc

    def stop_one(self, proc, timeout=15.0):
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except OSError:
                pass
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except OSError:
                    pass
                proc.wait()

    def stop_all(self):
        for proc, handle in reversed(self.procs):
            self.stop_one(proc)
            handle.close()
        self.procs = []


def wait_master(uri, timeout=30.0):
    import xmlrpc.client
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            xmlrpc.client.ServerProxy(uri).getPid("/bench_latency")
            return True
        except OSError:
            time.sleep(0.2)
    return False


# --- the stub, instrumented ---------------------------------------------------------------
def make_stub(scenario_name, rate, command_port, mocap_port, natnet_ports, seed, auth=None):
    """A StubServer as ``stub`` builds it (:func:`airground_formation.stub.build.build_stub`:
    NatNet 3.1, 120 Hz, default noise), which logs on time.time(): frames [(stamp,
    send_wall)], arrivals {body: [(values, wall)]} and the capture-instant map [(sim0,
    wall0)] of each run()."""
    from airground_formation.station import protocol as proto
    from airground_formation.study.scenario import load_scenario
    from airground_formation.stub.build import NatNetOptions, StubOptions, build_stub, starts_of
    from airground_formation.stub.server import StubServer
    from airground_formation.stub.world import StubConfig

    class LoggingStub(StubServer):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.frames, self.arrivals, self.segments = [], {b: [] for b in BODIES}, []
            self._stamp = None

        def _handle(self, link, frame):
            wall = time.time()
            if frame.type == proto.FrameType.TWIST and link.body in self.arrivals:
                try:
                    msg = proto.decode_twist(frame)
                    self.arrivals[link.body].append(((msg.v, msg.omega), wall))
                except proto.FrameError:
                    pass
            elif frame.type == proto.FrameType.ATTITUDE and link.body == "drone":
                try:
                    msg = proto.decode_attitude(frame)
                    self.arrivals["drone"].append(((msg.roll, msg.pitch), wall))
                except proto.FrameError:
                    pass
            super()._handle(link, frame)

        def run(self, duration=None):
            self.segments.append((self.world.time, time.time()))
            super().run(duration)

    stub = build_stub(StubOptions(starts_of(load_scenario(scenario_name)),
                                  StubConfig(seed=seed, stream_untracked=True),
                                  command_port=command_port, mocap_addr=("127.0.0.1", mocap_port),
                                  rate=rate, natnet=NatNetOptions("3.1", *natnet_ports),
                                  auth=auth),
                      server_class=LoggingStub)
    server, natnet = stub.server, stub.natnet
    build, send = natnet.frame, natnet.send

    def frame(number, stamp, bodies):
        server._stamp = stamp
        return build(number, stamp, bodies)

    def sent(data):
        send(data)
        server.frames.append((server._stamp, time.time()))

    natnet.frame, natnet.send = frame, sent
    return server


# --- one launch --------------------------------------------------------------------------
def read_steps(bag):
    """{body: [(values, own_stamp, ref_stamp, step_wall, step_time, compute, ok, trigger,
    compute_cpu)]}."""
    from rosbags.rosbag1 import Reader
    from airground_formation.study.bags import typestore
    store = typestore()
    out = {b: [] for b in BODIES}
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic.endswith("/control_step")]
        for conn, _, raw in reader.messages(connections=wanted):
            m = store.deserialize_ros1(raw, conn.msgtype)
            if m.body in out:
                own = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                out[m.body].append((tuple(float(v) for v in m.command), own,
                                    float(m.reference_stamp), m.wall_time, m.step_time,
                                    m.compute_time, m.ok, m.trigger, m.compute_cpu_time))
    return out


def phase_figures(server, steps, windows, rate):
    """The figures of one phase (wall window [t0, t1]) from the whole run's logs."""
    t0, t1 = windows
    segments = server.segments

    def capture_wall(stamp):
        k = max(bisect.bisect_right([s[0] for s in segments], stamp) - 1, 0)
        sim0, wall0 = segments[k]
        return wall0 + (stamp - sim0) / rate

    frames = sorted(server.frames)
    out = {"bodies": {}}
    pooled = {"processing": [], "pose_age": [], "pose_age_from_send": [], "compute": [],
              "relay_to_step": [], "step_to_arrival": []}
    for body in BODIES:
        # the phase's arrivals, and the steps that may have sent them (0.2 s either side)
        st = [s for s in steps[body] if t0 - 0.2 <= s[3] <= t1 + 0.2]
        ar = [a for a in server.arrivals[body] if t0 <= a[1] <= t1]
        res = latencies([(s[0], s[1], s[2], s[3]) for s in st], ar, frames, capture_wall)
        running = [s for s in st if s[6] and t0 <= s[3] <= t1]
        periods = [b[3] - a[3] for a, b in zip(st, st[1:]) if t0 <= a[3] and b[3] <= t1]
        compute = [s[5] for s in st if t0 <= s[3] <= t1]
        compute_cpu = [s[8] for s in st if t0 <= s[3] <= t1]
        triggers = {}
        for s in st:
            if t0 <= s[3] <= t1:
                triggers[s[7]] = triggers.get(s[7], 0) + 1
        refs = [s for s in running if s[2] > 0 and abs(s[2] - s[1]) > STAMP_TOLERANCE]
        out["bodies"][body] = {
            "steps": len(compute), "steps_law_ran": len(running), "triggers": triggers,
            "commands_arrived": len(ar), "match": res["counts"],
            "processing_ms": summary_ms(res["processing"]),
            "pose_age_ms": summary_ms(res["pose_age"]),
            "pose_age_from_send_ms": summary_ms(res["pose_age_from_send"]),
            "frame_sent_to_step_ms": summary_ms(res["relay_to_step"]),
            "step_to_arrival_ms": summary_ms(res["step_to_arrival"]),
            "period_ms": summary_ms(periods, (1, 50, 99)),
            "compute_ms": summary_ms(compute),
            "compute_cpu_ms": summary_ms(compute_cpu),
            "reference_from_another_frame": len(refs),
        }
        for key in ("processing", "pose_age", "pose_age_from_send", "relay_to_step",
                    "step_to_arrival"):
            pooled[key] += res[key]
        pooled["compute"] += compute
    sends = [f[1] - capture_wall(f[0]) for f in frames if t0 <= f[1] <= t1]
    out["stub_send_delay_ms"] = summary_ms(sends)
    out["pooled"] = {k: summary_ms(v) for k, v in pooled.items()}
    out["commands"] = min(b["match"]["matched"] for b in out["bodies"].values())
    return out


def run_launch(args, trigger, workdir, env0):
    """One launch of sim.launch (stub:=false) with the in-process stub: warm-up, the
    unloaded phase, the loaded phase (unless --no-hog). Returns the figures."""
    tag = "{}".format(trigger)
    wd = os.path.join(workdir, tag)
    os.makedirs(wd)
    master_port, command_port = free_port(), free_port()
    mocap_port, nat_cmd, nat_data = free_port("udp"), free_port("udp"), free_port("udp")
    uri = "http://127.0.0.1:{}".format(master_port)
    env = dict(env0, ROS_MASTER_URI=uri, ROS_HOME=os.path.join(wd, "ros_home"),
               ROS_IP="127.0.0.1")
    group = Group()
    phase_s = args.commands * CONTROL_PERIOD / args.rate * 1.15 + 2.0   # wall s per phase
    # --unsigned: both ends asked for it (a peer with neither a key nor --insecure refuses
    # to start), and sim.launch's key_file empty (roslaunch drops an empty key_file:=; the
    # environment's AIRGROUND_KEY_FILE, its default, is emptied instead)
    unsigned = not args.key_file
    if unsigned:
        env["AIRGROUND_KEY_FILE"] = ""
    try:
        from airground_formation.station.signing import auth_from
        server = make_stub(args.scenario, args.rate, command_port, mocap_port,
                           (nat_cmd, nat_data), args.seed,
                           auth_from(args.key_file, insecure=unsigned))
        launch = group.start(
            ["roslaunch", "-p", str(master_port), "airground_formation", "sim.launch",
             "stub:=false", "publish_steps:=true", "trigger:=" + trigger,
             "scenario:=" + args.scenario, "rate:={}".format(args.rate),
             "command_port:={}".format(server.port), "mocap_port:={}".format(mocap_port),
             "natnet_command_port:={}".format(nat_cmd),
             "natnet_data_port:={}".format(nat_data), "respawn:=false",
             "insecure:=true" if unsigned else "key_file:=" + args.key_file],
            env, os.path.join(wd, "roslaunch.log"))
        if not wait_master(uri):
            raise RuntimeError("the master on port {} did not come up".format(master_port))
        bag = os.path.join(wd, "steps.bag")
        recorder = group.start(["rosbag", "record", "--tcpnodelay", "-O", bag] +
                               ["/{}/control_step".format(b) for b in BODIES],
                               env, os.path.join(wd, "rosbag.log"))
        anchor_out = os.path.join(wd, "two_hop.txt")
        anchors = []
        if not args.no_anchor:
            for role, extra in (("sub", ["--out", anchor_out]), ("relay", []),
                                ("pub", ["--rate", "120"])):
                anchors.append(group.start([sys.executable, os.path.join(HERE,
                                                                         "rospy_two_hop.py"),
                                            role] + extra, env,
                                           os.path.join(wd, "two_hop_" + role + ".log")))
        # warm-up: until each robot's commands are non-zero (the supervisor started)
        log("{}: graph on master port {}, stub on tcp {}; warming up".format(
            trigger, master_port, server.port))
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline:
            server.run(duration=0.5 * args.rate)
            if launch.poll() is not None:
                raise RuntimeError("roslaunch ended early (log: {})".format(
                    os.path.join(wd, "roslaunch.log")))
            if all(any(v != (0.0, 0.0) for v, _ in server.arrivals[b][-20:]) for b in BODIES):
                break
        else:
            raise RuntimeError("the robots were never commanded within 90 s")
        server.run(duration=1.0 * args.rate)   # past the start's transient
        nodes = node_pids(launch.pid)
        nodes["stub (bench process)"] = os.getpid()
        phases = {}
        kinds = ["unloaded"] + ([] if args.no_hog else ["loaded"])
        for kind in kinds:
            log("{}: {} phase, {:.0f} s".format(trigger, kind, phase_s))
            cpu0 = {n: cpu_seconds(p) for n, p in nodes.items()}
            own0, busy0 = own_cpu_seconds(), machine_busy()
            t0 = time.time()
            if kind == "loaded":
                with Hog():
                    server.run(duration=phase_s * args.rate)
            else:
                server.run(duration=phase_s * args.rate)
            t1 = time.time()
            own1, busy1 = own_cpu_seconds(), machine_busy()
            cpu1 = {n: cpu_seconds(p) for n, p in nodes.items()}
            share = {n: round(100.0 * (cpu1[n] - cpu0[n]) / (t1 - t0), 1) for n in nodes
                     if cpu0[n] is not None and cpu1[n] is not None}
            phases[kind] = {"window": (t0, t1), "cpu_percent": share,
                            "others_cpu_percent": others_percent(busy0, busy1, own0, own1,
                                                                 t1 - t0),
                            "load_average": round(os.getloadavg()[0], 2)}
            if phases[kind]["others_cpu_percent"] > OTHERS_WARNING:
                log("{}: {} phase: other processes took {}% of a core: the figures are "
                    "not this graph's alone".format(trigger, kind,
                                                    phases[kind]["others_cpu_percent"]))
        server.run(duration=0.5 * args.rate)   # the steps just after the phase are recorded
    finally:
        group.stop_all()
        try:
            server.close()
        except Exception:   # noqa: BLE001 (never built, or half)
            pass
    steps = read_steps(bag)
    anchor = []
    if os.path.exists(anchor_out):
        with open(anchor_out, encoding="utf-8") as handle:
            for line in handle:
                parts = line.split()
                if len(parts) == 2:
                    anchor.append((float(parts[0]), float(parts[1])))
    out = {}
    for kind, ph in phases.items():
        fig = phase_figures(server, steps, ph["window"], args.rate)
        fig["cpu_percent"] = ph["cpu_percent"]
        fig["others_cpu_percent"] = ph["others_cpu_percent"]
        fig["load_average"] = ph["load_average"]
        t0, t1 = ph["window"]
        fig["rospy_two_hop_ms"] = summary_ms([lat for w, lat in anchor if t0 <= w <= t1])
        fig["wall_s"] = round(t1 - t0, 1)
        out[kind] = fig
    # the figures are those of signed links: every frame the stub used was signed
    links = server.auth.counters
    log("{}: the stub's command links: {}".format(trigger, links.summary()))
    if not unsigned and (links.signed == 0 or links.insecure or links.refused):
        raise RuntimeError("the command links did not run signed: " + links.summary())
    return out


def _extreme(fn, values):
    values = [v for v in values if v is not None]
    return fn(values) if values else None


def headline(fig):
    """The flat figures of one phase (ms)."""
    pooled, bodies = fig["pooled"], fig["bodies"]
    return {
        "commands": fig["commands"],
        "processing_median_ms": pooled["processing"]["p50"],
        "processing_p99_ms": pooled["processing"]["p99"],
        "pose_age_median_ms": pooled["pose_age"]["p50"],
        "pose_age_p99_ms": pooled["pose_age"]["p99"],
        "step_p99_ms": _extreme(max, [b["compute_ms"]["p99"] for b in bodies.values()]),
        "step_median_ms": _extreme(max, [b["compute_ms"]["p50"] for b in bodies.values()]),
        "step_cpu_p99_ms": _extreme(max, [b["compute_cpu_ms"]["p99"] for b in bodies.values()]),
        "period_p1_ms": _extreme(min, [b["period_ms"]["p1"] for b in bodies.values()]),
        "period_median_ms": _extreme(max, [b["period_ms"]["p50"] for b in bodies.values()]),
        "period_p99_ms": _extreme(max, [b["period_ms"]["p99"] for b in bodies.values()]),
        "rospy_two_hop_median_ms": fig["rospy_two_hop_ms"].get("p50"),
        "rospy_two_hop_p99_ms": fig["rospy_two_hop_ms"].get("p99"),
        "others_cpu_percent": fig["others_cpu_percent"],
    }


def verdicts(flat, label):
    lines = []
    for key, (limit, what) in TARGETS.items():
        value = flat.get(key)
        if value is None:
            lines.append("{}: {} not measured".format(label, what))
            continue
        met = value < limit
        lines.append("{}: {} {:.3f} ms, target < {:g} ms: {}".format(
            label, what, value, limit, "met" if met else
            "MISSED by {:.3f} ms".format(value - limit)))
    return lines


#: The shipped gains whose delay margins (synthesis/delay.py) the chain's delay is read against.
MARGIN_GAINS = ("gains_simulation.yaml", "gains_experiment.yaml", "gains_delay8.yaml")


def gains_margins():
    """{gains file: (delay margin in samples, dt, whether an unstable delay was found: False
    means the margin is at least the search's bound)} of the shipped gains."""
    from airground_formation.study.scenario import CONFIG_DIR
    from airground_formation.synthesis.delay import analyse_delay
    from airground_formation.synthesis.gains import load_controller_gains
    out = {}
    for name in MARGIN_GAINS:
        gains = load_controller_gains(os.path.join(CONFIG_DIR, name))
        margin = analyse_delay(gains, 0).margin
        out[name] = (margin.margin_steps, gains.model.dt, margin.first_unstable_steps is not None)
    return out


def delay_budget(fig, margins):
    """The chain's delay in one phase (ms): mocap capture -> frame sent (the stub), frame
    sent -> the controller's step (relay, ROS, the trigger's wait), step -> command at the
    robot (the step's call, the bridge, TCP), and the whole, capture -> command at the robot
    (the pose age: the input delay beyond the discrete model's own, which takes the command
    of sample k to act from k), against each shipped gains' delay margin."""
    pooled = fig["pooled"]
    total = pooled["pose_age"]["p99"]
    out = {"capture_to_sent_ms": fig["stub_send_delay_ms"],
           "sent_to_step_ms": pooled["relay_to_step"],
           "step_to_robot_ms": pooled["step_to_arrival"],
           "step_compute_ms": pooled["compute"], "capture_to_robot_ms": pooled["pose_age"],
           "margins": {}}
    for name, (steps, dt, bounded) in margins.items():
        budget = None if steps is None else 1000.0 * steps * dt
        out["margins"][name] = {
            "margin_steps": steps, "margin_ms": budget, "margin_is_lower_bound": not bounded,
            "headroom_ms": None if budget is None or total is None else round(budget - total, 3)}
    return out


def print_budget(label, budget):
    def pair(d):
        return "{} / {}".format(d.get("p50"), d.get("p99"))
    print("  delay budget ({}; p50 / p99 ms): capture -> frame sent {}; frame sent -> step {}; "
          "step -> command at the robot {} (the step's own call {}); capture -> command at the "
          "robot {}".format(label, pair(budget["capture_to_sent_ms"]),
                            pair(budget["sent_to_step_ms"]), pair(budget["step_to_robot_ms"]),
                            pair(budget["step_compute_ms"]),
                            pair(budget["capture_to_robot_ms"])))
    print("  against the shipped gains' delay margins: " + "; ".join(
        "{} {}{} samples ({} ms): headroom {} ms".format(
            name, ">= " if m["margin_is_lower_bound"] else "", m["margin_steps"],
            m["margin_ms"], m["headroom_ms"])
        for name, m in budget["margins"].items()))


def print_phase(label, fig):
    print("{} ({} s, stub send delay p99 {} ms):".format(label, fig["wall_s"],
                                                         fig["stub_send_delay_ms"]["p99"]))
    for body, b in fig["bodies"].items():
        print("  {:5s} cmds {:5d} matched ({} ambiguous, {} unmatched) | processing p50 {} "
              "p99 {} | pose age p50 {} p99 {} | period p1 {} p50 {} p99 {} | compute p50 {} "
              "p99 {} (CPU p99 {}) ms".format(
                  body, b["match"]["matched"], b["match"]["ambiguous"],
                  b["match"]["unmatched"], b["processing_ms"]["p50"],
                  b["processing_ms"]["p99"], b["pose_age_ms"]["p50"], b["pose_age_ms"]["p99"],
                  b["period_ms"]["p1"], b["period_ms"]["p50"], b["period_ms"]["p99"],
                  b["compute_ms"]["p50"], b["compute_ms"]["p99"], b["compute_cpu_ms"]["p99"]))
    print("  frame sent -> step p50 {} p99 {}; step -> command at the stub p50 {} p99 {} ms"
          .format(fig["pooled"]["relay_to_step"]["p50"], fig["pooled"]["relay_to_step"]["p99"],
                  fig["pooled"]["step_to_arrival"]["p50"],
                  fig["pooled"]["step_to_arrival"]["p99"]))
    print("  rospy two-hop anchor: p50 {} p99 {} ms over {}".format(
        fig["rospy_two_hop_ms"].get("p50"), fig["rospy_two_hop_ms"].get("p99"),
        fig["rospy_two_hop_ms"]["n"]))
    print("  other processes on the machine: {}% of a core{}; load average {}".format(
        fig["others_cpu_percent"], " (CONTAMINATED: not this graph's figures alone)"
        if fig["others_cpu_percent"] > OTHERS_WARNING else "", fig["load_average"]))
    print("  CPU %: " + ", ".join("{} {}".format(n, v) for n, v in
                                  sorted(fig["cpu_percent"].items())))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     epilog=__doc__.split("\n\n", 1)[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--commands", type=int, default=1200,
                        help="commands per robot and phase to aim at (>= 1000 needed; 1200: "
                             "about 30 s per phase at rate 1)")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="the stub's real-time factor (1: latencies in the lab's terms)")
    parser.add_argument("--triggers", default="timer,pose",
                        help="controller triggers to launch in turn: timer (the default of "
                             "the launch files), pose (event-driven) (default: %(default)s)")
    parser.add_argument("--scenario", default="triangle_top")
    parser.add_argument("--seed", type=int, default=0, help="the stub's noise seed")
    parser.add_argument("--no-hog", action="store_true", help="skip the loaded phase")
    parser.add_argument("--no-anchor", action="store_true",
                        help="skip the rospy two-hop anchor")
    parser.add_argument("--min-commands", type=int, default=1000,
                        help="fewer matched commands per robot in a phase: exit 1 (1000)")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when the shipped default (trigger timer, unloaded) misses "
                             "a target, as bench_guard and bench_simulate do (default: the "
                             "verdicts are printed and the exit status is 0 once it ran)")
    parser.add_argument("--json", metavar="OUT.json", help="write every figure there")
    parser.add_argument("--key-file", metavar="FILE",
                        help="the command links' key (default: a fresh one in the bench's "
                             "work folder: the links are signed, as make run's)")
    parser.add_argument("--unsigned", action="store_true",
                        help="unsigned command links (the figures before signing)")
    args = parser.parse_args(argv)
    triggers = [t for t in args.triggers.split(",") if t]
    if not triggers or any(t not in ("timer", "pose") for t in triggers):
        parser.error("--triggers: timer and/or pose")
    if not (args.rate > 0 and args.commands > 0):
        parser.error("--rate and --commands must be positive")
    # a SIGTERM unwinds like CTRL-C: the hog and the graph are stopped on the way out
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    env = dict(os.environ)
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_latency_") as workdir:
        if args.unsigned:
            args.key_file = None
        elif not args.key_file:
            from airground_formation.station.signing import write_key
            args.key_file = os.path.join(workdir, "bench.key")
            write_key(args.key_file)
        print("bench_latency: command links {}".format(
            "signed (key {})".format(args.key_file) if args.key_file else "unsigned"),
            file=sys.stderr)
        for trigger in triggers:
            try:
                results[trigger] = run_launch(args, trigger, workdir, env)
            except (RuntimeError, OSError) as exc:
                print("bench_latency: trigger {}: {}".format(trigger, exc), file=sys.stderr)
                logdir = os.path.join(workdir, trigger)
                for name in ("roslaunch.log",):
                    path = os.path.join(logdir, name)
                    if os.path.exists(path):
                        with open(path, encoding="utf-8", errors="replace") as handle:
                            sys.stderr.write(handle.read()[-3000:])
                return 1
    ok = True
    flat = {}
    margins = gains_margins()
    budgets = {}
    for trigger, res in results.items():
        for kind, fig in res.items():
            label = "{} trigger, {}".format(trigger, kind)
            print_phase(label, fig)
            budgets[(trigger, kind)] = delay_budget(fig, margins)
            print_budget(label, budgets[(trigger, kind)])
            for line in verdicts(headline(fig), label):
                print("  " + line)
            if fig["commands"] < args.min_commands:
                ok = False
                print("  too few matched commands: {} < {}".format(fig["commands"],
                                                                    args.min_commands))
    base = results.get("timer") or results[triggers[0]]
    flat["trigger"] = "timer" if "timer" in results else triggers[0]
    flat.update(headline(base["unloaded"]))
    if "loaded" in base:
        loaded = headline(base["loaded"])
        for key in ("commands", "processing_median_ms", "processing_p99_ms", "pose_age_p99_ms",
                    "step_p99_ms", "step_cpu_p99_ms", "period_p99_ms", "rospy_two_hop_median_ms",
                    "rospy_two_hop_p99_ms", "others_cpu_percent"):
            flat["loaded_" + key] = loaded[key]
    flat["cpu_percent"] = base["unloaded"]["cpu_percent"]
    flat["delay_budget"] = budgets[(flat["trigger"], "unloaded")]
    flat["targets_met"] = {k: (flat[k] is not None and flat[k] < lim)
                           for k, (lim, _) in TARGETS.items()}
    if "pose" in results and flat["trigger"] != "pose":
        pose = {"unloaded": headline(results["pose"]["unloaded"])}
        if "loaded" in results["pose"]:
            pose["loaded"] = headline(results["pose"]["loaded"])
        flat["pose_trigger"] = pose
    flat["rate"] = args.rate
    flat["signed"] = bool(args.key_file)
    missed = [k for k, met in flat["targets_met"].items() if not met]
    print("bench_latency: targets (trigger {}, unloaded) {}".format(
        flat["trigger"], "met" if not missed else "MISSED: " + ", ".join(missed)))
    if args.strict and missed:
        ok = False
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"args": vars(args), "summary": flat, "results": results}, handle,
                      indent=1)
    print(json.dumps(flat))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
