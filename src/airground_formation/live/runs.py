"""Runs of the stub-backed live graph, read back from their bags (Section 5 on the graph).

One run is ``roslaunch airground_formation sim.launch`` of a scenario with the stub
standing in for the testbed (the full drone model (3)-(4) with its attitude loop, mocap
noise and latency, real sockets), recorded, and analysed here without ROS: t-bar from the
supervisor's start (the one start of every agent), t-bar_1 and t-bar_2, the smallest
G1-G2 centre distance and whether G1 and G2 collided. roslaunch is a subprocess: this
module imports no ROS package. Every launch has a master port and stub ports of its own,
so nothing else on the machine is disturbed and nothing is reused between runs.
"""

import glob
import math
import os
import re
import shutil
import subprocess
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from airground_formation.analysis.bag_analysis import analyze_bag
from airground_formation.errors import AirGroundError
from airground_formation.ports import free_port
from airground_formation.study.scenario import load_scenario

#: The scenarios of Section 5: the three shapes, the cones, the cones swapped, the jammer.
LIVE_SCENARIOS = ("exp_triangle_top", "exp_line_segment", "exp_triangle_right", "cones",
                  "cones_swapped", "jammer")
#: s of simulated time a jammer run goes on after the jammer's last waypoint.
JAMMER_TAIL = 12.0
#: s the formation must hold before a run without a jammer ends.
HOLD = 2.0


class LiveGraphError(AirGroundError):
    """A live run could not be made (no roslaunch, no bag)."""


@dataclass
class LiveRun:
    """One live run. Times in s of simulated time from the supervisor's start."""
    scenario: str
    seed: int
    rate: float
    t_bar: Optional[float]
    t_bar_1: Optional[float]
    t_bar_2: Optional[float]
    collided: bool
    min_d12: Optional[float]
    sim_s: Optional[float]        # simulated time the stub ran
    wall_s: float                 # wall time of the whole launch
    paced_wall_s: Optional[float]  # wall time the stub stood still for the station
    returncode: int
    error: Optional[str] = None

    def as_dict(self) -> Dict[str, Any]:
        return asdict(self)


def launch_args(scenario: str, seed: int, rate: float, bag_dir: str,
                ports: Sequence[int]) -> List[str]:
    """sim.launch's arguments for one recorded run of ``scenario`` with stub seed ``seed``:
    a jammer scenario runs its scripted jammer until JAMMER_TAIL after its last waypoint,
    any other until the formation held HOLD s (or the scenario's duration)."""
    sc = load_scenario(scenario)
    args = ["scenario:=" + scenario, "rate:={:g}".format(rate), "record:=true",
            "bag_dir:=" + bag_dir, "update_frequency:=50",
            "stub_args:=--seed {:d}".format(seed),
            "command_port:={}".format(ports[0]), "mocap_port:={}".format(ports[1]),
            "natnet_command_port:={}".format(ports[2]),
            "natnet_data_port:={}".format(ports[3])]
    if sc.jammer_start is not None:
        last = max((leg.at for leg in sc.jammer_path), default=0.0)
        args += ["jammer:=true", "jammer_script:=true" if sc.jammer_path else
                 "jammer_script:=false", "hold_time:=0",
                 "duration:={:g}".format(last + JAMMER_TAIL)]
    else:
        args += ["hold_time:={:g}".format(HOLD), "duration:={:g}".format(sc.duration)]
    return args


def supervisor_start(path: str) -> Optional[float]:
    """The start time (s, stamp) the supervisor gave in the bag (None: never started)."""
    from rosbags.rosbag1 import Reader
    from airground_formation.study.bags import typestore
    store = typestore()
    with Reader(path) as reader:
        wanted = [c for c in reader.connections if c.topic == "/formation/state"]
        for conn, _, raw in reader.messages(connections=wanted):
            msg = store.deserialize_ros1(raw, conn.msgtype)
            if msg.state == 1:
                return msg.start_time.sec + msg.start_time.nanosec * 1e-9
    return None


def monitor_last(path: str) -> Optional[Tuple[float, Optional[float], float]]:
    """The formation monitor's last /formation/error of the bag: (t-bar or None when not
    settled then, held_for, and the stamp of the newest pose sample it had looked at,
    start + t-bar + held_for, None when not settled); None: no such message."""
    from rosbags.rosbag1 import Reader
    from airground_formation.study.bags import typestore
    store = typestore()
    last = None
    with Reader(path) as reader:
        wanted = [c for c in reader.connections if c.topic == "/formation/error"]
        for conn, _, raw in reader.messages(connections=wanted):
            last = store.deserialize_ros1(raw, conn.msgtype)
    if last is None:
        return None
    settled = last.t_bar >= 0.0
    start = supervisor_start(path)
    newest = start + last.t_bar + last.held_for if settled and start is not None else None
    return (last.t_bar if settled else None, last.held_for, newest)


def monitor_t_bar(path: str) -> Optional[float]:
    """The formation monitor's t-bar in its last /formation/error of the bag (None: not
    settled then)."""
    last = monitor_last(path)
    return None if last is None else last[0]


def monitor_and_analysis(path: str, scenario: str) -> Optional[Tuple[float, Optional[float]]]:
    """(the formation monitor's last t-bar in the bag, `analyze`'s t-bar on the same poses:
    from the supervisor's start to the newest sample the monitor had looked at); both from
    the start, s. None when the monitor never reported a settled formation. The two are
    equal to rounding: the monitor forms its samples as analyze does
    (:mod:`airground_formation.core.formation`)."""
    last = monitor_last(path)
    start = supervisor_start(path)
    if last is None or last[0] is None or start is None:
        return None
    t_bar, _, newest = last
    sc = load_scenario(scenario)
    origin = analyze_bag(path, sc).origin
    seen = analyze_bag(path, sc, start=start - origin, end=newest - origin + 1e-6)
    return t_bar, None if seen.t_bar is None else seen.t_bar - (start - origin)


def first_pose_stamp(path: str) -> Optional[float]:
    """The first stamp of any body's pose in the bag (the analysis' time origin)."""
    from airground_formation.analysis.bagfile import PoseStreams
    topics = {"/vrpn_client_node/{}/pose".format(b): b for b in ("drone", "g1", "g2")}
    first = [math.inf]

    def on_block(_topic, rows):
        if len(rows):
            first[0] = min(first[0], float(rows[:, 1].min()))
    PoseStreams(path, topics, on_block).read()
    return first[0] if math.isfinite(first[0]) else None


def read_run(path: str, scenario: str) -> Dict[str, Any]:
    """t-bars (from the supervisor's start), the collision and the smallest G1-G2 centre
    distance of the recorded run in ``path``."""
    start, origin = supervisor_start(path), first_pose_stamp(path)
    if start is None or origin is None:
        raise LiveGraphError("{}: {}".format(path, "the supervisor never started the run"
                                             if start is None else "no pose in the bag"))
    offset = max(0.0, start - origin)  # the analysis counts from the first pose
    res = analyze_bag(path, load_scenario(scenario), start=offset)
    shift = start - (origin if res.origin is None else res.origin)

    def since_start(t):
        return None if t is None else round(t - shift, 3)
    return {"t_bar": since_start(res.t_bar), "t_bar_1": since_start(res.t_bar_1),
            "t_bar_2": since_start(res.t_bar_2), "collided": res.collided,
            "min_d12": round(res.min_center_distance_12, 4)}


def links_key(folder: str) -> str:
    """A new key for a run's command links, in ``folder`` (the stub and the bridge refuse
    to start without one; docs/protocol.md, "Signed frames"): 32 random bytes as 64 hex
    digits and a newline, mode 0600, the format of station.signing.write_key, which this
    layer may not import."""
    path = os.path.join(folder, "links.key")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, (os.urandom(32).hex() + "\n").encode("ascii"))
    finally:
        os.close(fd)
    return path


#: How long (s) a run's master (roscore) has to answer before the run is given up:
#: roslaunch's own wait is 10 s (roslaunch.launch._TIMEOUT_MASTER_START), which a busy 2-core machine
#: starting several launches at once overran in CI ("could not contact master").
MASTER_START_TIMEOUT = 60.0


def _master_pid(uri: str, timeout: float) -> Optional[int]:
    """The PID the master at ``uri`` gives for getPid within ``timeout`` s, or None (no
    answer, or an answer that is not the master API's: every wait is bounded)."""
    import http.client
    import xml.parsers.expat
    import xmlrpc.client

    class _Transport(xmlrpc.client.Transport):
        def make_connection(self, host):
            conn = super().make_connection(host)
            conn.timeout = timeout
            return conn

    try:
        code, _, pid = xmlrpc.client.ServerProxy(uri, transport=_Transport()).getPid(
            "/live_runs")
    except (OSError, xmlrpc.client.Error, http.client.HTTPException,
            xml.parsers.expat.ExpatError, ValueError, TypeError):
        return None
    return pid if code == 1 and isinstance(pid, int) else None


def _parent_pid(pid: int) -> Optional[int]:
    """The parent of ``pid`` from /proc (None where it cannot be read)."""
    try:
        with open("/proc/{}/stat".format(pid), encoding="ascii", errors="replace") as handle:
            return int(handle.read().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def start_master(port: int, env: Mapping[str, str],
                 timeout: float = MASTER_START_TIMEOUT) -> subprocess.Popen:
    """``roscore -p port`` (the master and rosout, as roslaunch would start them), returned
    once its own master answers getPid over XML-RPC (the master API; a master of another
    process on the port is not taken for it), or LiveGraphError when it exits or has not
    answered within ``timeout``. Stopped again on every way out but the return."""
    if shutil.which("roscore", path=env.get("PATH")) is None:
        raise LiveGraphError("roscore is not on PATH: source the catkin workspace "
                             "(scripts/env.sh after make setup)")
    proc = subprocess.Popen(["roscore", "-p", str(port)], env=dict(env),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    uri = "http://127.0.0.1:{}".format(port)
    deadline = time.monotonic() + timeout
    try:
        while True:
            if proc.poll() is not None:
                raise LiveGraphError("the run's master on port {} exited with {} before it "
                                     "answered (another master there?)".format(
                                         port, proc.returncode))
            pid = _master_pid(uri, max(1.0, min(5.0, deadline - time.monotonic())))
            if pid is not None and (pid == proc.pid or _parent_pid(pid) == proc.pid):
                return proc
            if time.monotonic() > deadline:
                raise LiveGraphError("the run's master on port {} did not answer within "
                                     "{:g} s (is the port another program's?)".format(
                                         port, timeout))
            time.sleep(0.1)   # polling a process that is starting; the deadline bounds it
    except BaseException:
        stop_process(proc)
        raise


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGTERM, then SIGKILL after ``timeout`` s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_live(scenario: str, seed: int, rate: float, workdir: str,
             env: Optional[Mapping[str, str]] = None, keep: bool = False) -> LiveRun:
    """Launch, record and read back one run of ``scenario`` with stub seed ``seed`` at
    real-time factor ``rate`` (paced: sim.launch's default ``max_lag``). ``workdir``
    holds the run's bag and ROS logs, removed afterwards unless ``keep``."""
    if shutil.which("roslaunch", path=(env or os.environ).get("PATH")) is None:
        raise LiveGraphError("roslaunch is not on PATH: source the catkin workspace "
                             "(scripts/env.sh after make setup)")
    run_dir = os.path.join(workdir, "{}_seed{}".format(scenario, seed))
    os.makedirs(run_dir, exist_ok=True)
    master = free_port()
    ports = [free_port() for _ in range(4)]
    env = dict(os.environ if env is None else env,
               ROS_MASTER_URI="http://127.0.0.1:{}".format(master),
               ROS_HOME=os.path.join(run_dir, "ros_home"))
    if not env.get("AIRGROUND_KEY_FILE"):   # sim.launch's key_file: the links signed
        env["AIRGROUND_KEY_FILE"] = links_key(run_dir)
    sc = load_scenario(scenario)
    # the master first, waited for: roslaunch then finds it at ROS_MASTER_URI
    try:
        master_proc = start_master(master, env)
    except LiveGraphError as exc:
        if not keep:
            shutil.rmtree(run_dir, ignore_errors=True)
        return LiveRun(scenario, seed, rate, None, None, None, False, None, None, 0.0, None,
                       -1, error=str(exc))
    t0 = time.monotonic()
    try:
        cmd = ["roslaunch", "airground_formation", "sim.launch"] + \
            launch_args(scenario, seed, rate, run_dir, ports)
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              universal_newlines=True, timeout=120 + 4 * sc.duration / rate)
        out, code = proc.stdout, proc.returncode
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout or ""
        out, code = out if isinstance(out, str) else out.decode(errors="replace"), -1
    finally:
        stop_process(master_proc)
    wall = time.monotonic() - t0
    paced = re.search(r"paced: held back in \d+ passes, ([\d.]+) s of wall time", out)
    stopped = re.search(r"stub: stopped at t = ([\d.]+) s", out)
    run = LiveRun(scenario, seed, rate, None, None, None, False, None,
                  float(stopped.group(1)) if stopped else None, round(wall, 1),
                  float(paced.group(1)) if paced else None, code)
    bags = glob.glob(os.path.join(run_dir, "*.bag"))
    try:
        if len(bags) != 1:
            run.error = "expected one bag, found {} (launch exit {}; last output: {})".format(
                len(bags), code, " | ".join(out.strip().splitlines()[-3:]))
        else:
            for key, value in read_run(bags[0], scenario).items():
                setattr(run, key, value)
    except (AirGroundError, OSError, ValueError) as exc:
        run.error = str(exc)
    finally:
        if not keep:
            shutil.rmtree(run_dir, ignore_errors=True)
    return run


def run_campaign(scenarios: Sequence[str], seeds: Sequence[int], rate: float, workdir: str,
                 report: Optional[Callable[[str], None]] = None,
                 env: Optional[Mapping[str, str]] = None, jobs: int = 1) -> List[LiveRun]:
    """Every scenario with every seed, ``jobs`` launches at a time (each on its own master
    and ports; paced, so launches side by side slow each other down, not the loop's
    faithfulness); ``report`` gets a line per run as it ends. In scenario, seed order."""
    from concurrent.futures import ThreadPoolExecutor, as_completed
    if jobs < 1:
        raise ValueError("jobs must be at least 1, got {!r}".format(jobs))
    todo = [(scenario, seed) for scenario in scenarios for seed in seeds]
    done = {}
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_live, sc, seed, rate, workdir, env): (sc, seed)
                   for sc, seed in todo}
        for future in as_completed(futures):
            run = future.result()
            done[futures[future]] = run
            if report is not None:
                report("live {}/{}: {} seed {}: t-bar {}, min d12 {}, {:.0f} s wall{}".format(
                    len(done), len(todo), run.scenario, run.seed, run.t_bar, run.min_d12,
                    run.wall_s, "; " + run.error if run.error else ""))
    return [done[key] for key in todo]
