"""rviz, installed and looked at (issue 15, item 2).

* test_replay_monitor_agrees_with_analyze: replay.launch (rviz:=false) plays a bag of an
  offline run (``simulate --bag``); the formation monitor's t-bar on /formation/error
  is ``analyze``'s on the same poses, to a microsecond, however late the monitor looks.
* test_rviz_draws_the_fleet: under Xvfb, replay.launch with rviz and config/formation.rviz
  shows the bag once the formation has formed; a screenshot (imagemagick's ``import``)
  has each body's colour where its pose projects, the desired formation's line, and
  rviz's Displays panel shows no error.
* test_the_rviz_check_sees_a_missing_body: the same look at an rviz whose G1 display
  listens to a topic nobody publishes (G1 "remapped away") finds G1, and only G1, missing:
  the look can fail.
* run_live_rviz_check (not collected: the main session runs it): the same look at
  ``sim.launch rviz:=true``, once the formation is held; run_live_tf_check: the relay's
  TF world -> <body>, through a real TF consumer (tf2_ros), equals the bodies' poses.

Skipped, with the reason printed, only when rviz, Xvfb or import are not installed
(``make setup`` installs them). Every wait is on a condition with a deadline: the
deadlines end a hung run, no verdict depends on how fast the machine is.
"""

import contextlib
import json
import math
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import time

import pytest
import yaml

from airground_formation.ports import free_port

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REPLAY = os.path.join(ROOT, "launch", "replay.launch")
SIM = os.path.join(ROOT, "launch", "sim.launch")
RVIZ_CONFIG = os.path.join(ROOT, "config", "formation.rviz")
PROBE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "replay_probe.py")
SCENARIO = os.path.join(ROOT, "config", "scenarios", "triangle_top.yaml")
BODIES = {"drone": "Drone", "g1": "G1", "g2": "G2"}   # body: its Pose display in the config
SCREEN = (1280, 1024)
# rviz's status colours (rviz/properties/status_property.cpp): the text of a display or
# of "Global Status" in the Displays panel is drawn in them; an Ok display's name in blue
# (rviz/display.cpp).
STATUS_WARN = (192, 128, 0)
STATUS_ERROR = (192, 32, 32)
DISPLAY_OK = (40, 120, 197)
DEFAULT_BACKGROUND = (48, 48, 48)


def need_tools():
    missing = [exe for exe in ("rviz", "Xvfb", "import") if shutil.which(exe) is None]
    if missing:
        reason = ("rviz screenshot test skipped: {} not installed ('make setup' installs rviz, "
                  "xvfb and imagemagick)".format(", ".join(missing)))
        print(reason, file=sys.stderr)
        pytest.skip(reason)


# ---------------------------------------------------------------- bag and graph

@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    """A bag of the offline run of triangle_top, cut at 62 s (t-bar is 54.7 s: the
    formation then holds for 7 s to the end, so the last stretch is the settled one),
    with analyze's answer on it and its control period (the spacing of /formation/error)."""
    import rosbag
    tmp = tmp_path_factory.mktemp("rviz_bag")
    scenario = tmp / "triangle_top.yaml"
    text = open(SCENARIO).read()
    assert "duration: 120.0" in text
    scenario.write_text(text.replace("duration: 120.0", "duration: 62.0 "))
    bag = tmp / "triangle_top.bag"
    cmd = [sys.executable, "-m", "airground_formation"]
    subprocess.run(cmd + ["simulate", "--scenario", str(scenario), "--bag", str(bag)],
                   check=True, stdout=subprocess.DEVNULL, timeout=600)
    out = subprocess.run(cmd + ["analyze", str(bag), "--scenario", str(scenario), "--json"],
                         check=True, stdout=subprocess.PIPE, universal_newlines=True,
                         timeout=600).stdout
    report = json.loads(out)
    with rosbag.Bag(str(bag)) as b:
        stamps = [m.header.stamp.to_sec() for _, m, _ in b.read_messages(["/formation/error"])]
        drone = [m.header.stamp.to_sec() for _, m, _ in
                 b.read_messages(["/vrpn_client_node/drone/pose"])]
        start = b.get_start_time()
    def median_step(times):
        steps = sorted(b2 - b1 for b1, b2 in zip(times, times[1:]))
        return steps[len(steps) // 2]
    return {"bag": str(bag), "scenario": str(scenario), "analyze": report,
            "dt": median_step(stamps), "pose_period": median_step(drone), "start": start,
            "end": stamps[-1]}


def graph_env(ros_env, tmp_path, display=None):
    env = dict(ros_env)
    port = free_port()
    env["ROS_MASTER_URI"] = "http://127.0.0.1:{}".format(port)
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    if display is not None:
        env["DISPLAY"] = display
        env["LIBGL_ALWAYS_SOFTWARE"] = "1"   # Mesa's llvmpipe: no GPU here
    return env, port


def stop(proc, timeout=30.0):
    """SIGINT to the process group of a roslaunch or Xvfb that this test started, then
    SIGKILL if it is still there after ``timeout``."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=timeout)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


@contextlib.contextmanager
def launched(launch_file, args, env, port, log_path):
    log = open(str(log_path), "w")
    proc = subprocess.Popen(["roslaunch", "-p", str(port), launch_file] + args, env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        yield proc
    finally:
        stop(proc)
        log.close()


@contextlib.contextmanager
def xvfb(deadline_s=60.0):
    """An Xvfb on a display it picks itself (-displayfd): never one already in use."""
    proc = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0",
                             "{}x{}x24".format(*SCREEN), "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], deadline_s)
        line = proc.stdout.readline().decode().strip() if ready else ""
        if not line.isdigit():
            pytest.fail("Xvfb did not report a display within {} s".format(deadline_s))
        yield ":" + line
    finally:
        stop(proc, timeout=10.0)


def tail(path, n=40):
    try:
        return "".join(open(str(path)).readlines()[-n:])
    except OSError:
        return "(no log)"


def rviz_log_errors(ros_home):
    """ERROR and FATAL lines that rviz sent to /rosout (the master's rosout.log)."""
    found = []
    for folder, _, files in os.walk(str(ros_home)):
        for name in files:
            if name == "rosout.log":
                for line in open(os.path.join(folder, name), errors="replace"):
                    parts = line.split()
                    if len(parts) > 2 and parts[1] in ("ERROR", "FATAL") and parts[2] == "/rviz":
                        found.append(line.strip())
    return found


# ---------------------------------------------------------------- the monitor on a replay

def test_replay_monitor_agrees_with_analyze(ros_env, sim_bag, tmp_path):
    """The monitor's t-bar on the replay (its last value: the stretch that held to the
    end) is analyze's on the same poses, to a microsecond: the monitor forms a sample at
    every drone pose, as analyze does, and times t-bar by the poses' stamps, so when its
    ticks look at them (every dt, however the machine schedules the player and the
    monitor) does not matter. analyze is run on the bag up to the newest sample the
    monitor had looked at (t-bar + held_for from the first pose); on the whole bag it
    gives the same, as the formation holds to the end. The player starts paused and the
    probe unpauses it once the monitor is connected to the player on the three pose
    topics, so the monitor sees the bag from its first pose (its t = 0, analyze's too).
    Before the monitor formed its samples so, it looked at the newest poses at each tick
    and a loaded machine saw it 0.033 s off analyze."""
    from airground_formation.analysis.bag_analysis import analyze_bag
    from airground_formation.study.scenario import load_scenario
    env, port = graph_env(ros_env, tmp_path)
    out = tmp_path / "monitor.json"
    args = ["bag:=" + sim_bag["bag"], "scenario:=" + sim_bag["scenario"], "rviz:=false",
            "pause:=true", "rate:=1"]
    with launched(REPLAY, args, env, port, tmp_path / "replay.log"):
        probe = subprocess.run([sys.executable, PROBE, "monitor", str(out), "600"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               universal_newlines=True, timeout=700)
    assert probe.returncode == 0, probe.stdout + tail(tmp_path / "replay.log")
    rows = json.load(open(str(out)))["rows"]
    assert rows, "no /formation/error during the replay\n" + tail(tmp_path / "replay.log")
    held = [r for r in rows if not math.isnan(r[1])]
    assert held, "the monitor never reported t-bar on the replay"
    last_stamp, t_bar, held_for = rows[-1]
    assert not math.isnan(t_bar), "the formation was not held at the end of the replay"
    seen = analyze_bag(sim_bag["bag"], load_scenario(sim_bag["scenario"]),
                       end=t_bar + held_for + 1e-6)
    whole = sim_bag["analyze"]["t_bar"]
    print("monitor t_bar {!r} s, analyze up to its last sample {!r} s, on the whole bag "
          "{!r} s, {} messages".format(t_bar, seen.t_bar, whole, len(rows)))
    assert seen.t_bar == pytest.approx(t_bar, abs=1e-6), (t_bar, seen.t_bar)
    assert whole == pytest.approx(t_bar, abs=1e-6), (t_bar, whole)


# ---------------------------------------------------------------- rviz, looked at

def rviz_config():
    with open(RVIZ_CONFIG) as handle:
        return yaml.safe_load(handle)


def display(config, name):
    for d in config["Visualization Manager"]["Displays"]:
        if d.get("Name") == name:
            return d
    raise KeyError(name)


def rgb(text):
    return tuple(int(v) for v in str(text).split(";"))


def render_panel(img):
    """(x0, y0, x1, y1) of rviz's render panel: the rectangle of its background colour
    (most of the panel, between grid lines and bodies), found from the image itself."""
    bg = (img == DEFAULT_BACKGROUND).all(axis=-1)
    cols, rows = bg.sum(axis=0), bg.sum(axis=1)
    if cols.max() < 100 or rows.max() < 100:
        return None

    # the grid's lines cross the panel: its columns and rows hold fewer background
    # pixels, so the panel is the span of the columns (rows) that are mostly background
    xs = [i for i, n in enumerate(cols) if n >= 0.5 * cols.max()]
    ys = [i for i, n in enumerate(rows) if n >= 0.5 * rows.max()]
    x0, x1, y0, y1 = xs[0], xs[-1] + 1, ys[0], ys[-1] + 1
    return x0, y0, x1, y1   # x1, y1 exclusive


def of_colour(img, colour):
    """Pixels of a shaded or blended ``colour`` (one channel dominant, as the displays'
    red, blue and green): that channel stands out of the other two, which stay alike."""
    import numpy as np
    c = int(np.argmax(colour))
    others = [k for k in range(3) if k != c]
    px = img.astype(int)
    excess = px[..., c] - np.maximum(px[..., others[0]], px[..., others[1]])
    return (excess >= 0.35 * colour[c]) & (np.abs(px[..., others[0]] - px[..., others[1]]) <= 40)


def look(png, poses, markers, config=None):
    """What the screenshot ``png`` shows: (problems, facts). ``poses``: body -> {x, y, yaw}
    (the poses rviz was last sent); ``markers``: the monitor's /formation/markers as the
    probe received them (the black line "desired" through the desired points, and in
    "goals" a sphere at each desired point in the colour of the body to be there). Empty problems: every body drawn where its pose
    projects, the desired formation drawn, and no error in rviz's Displays panel."""
    import numpy as np
    from PIL import Image
    config = config or rviz_config()
    img = np.asarray(Image.open(str(png)).convert("RGB"))
    problems, facts = [], {}
    panel = render_panel(img)
    if panel is None:
        return ["no render panel in the screenshot"], facts
    x0, y0, x1, y1 = panel
    facts["panel"] = panel
    view = config["Visualization Manager"]["Views"]["Current"]
    scale = float(view["Scale"])
    cx = (x0 + x1) / 2.0 - scale * float(view.get("X", 0.0))
    cy = (y0 + y1) / 2.0 + scale * float(view.get("Y", 0.0))

    def project(x, y):   # TopDownOrtho: x to the right, y up, Scale px per m
        return cx + scale * x, cy - scale * y

    ys, xs = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    inside = (xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1)
    line = [m for m in markers if m["ns"] == "desired"][0]
    facts["desired_line"] = [p[:2] for p in line["points"]]
    spheres = [m for m in markers if m["ns"] == "goals"]

    def sphere_of(colour):
        """The goal sphere drawn in a body's colour: its pixels are the marker's, not the
        Pose display's, so they are left out of the body's."""
        for m in spheres:
            if int(np.argmax(m["rgba"][:3])) == int(np.argmax(colour)):
                u, v = project(m["x"], m["y"])
                return (xs - u) ** 2 + (ys - v) ** 2 <= (scale * m["scale"] / 2.0 + 2.0) ** 2
        return np.zeros(img.shape[:2], bool)

    for body, name in BODIES.items():
        d = display(config, name)
        colour = rgb(d["Color"])
        length = float(d.get("Shaft Length", 1.0)) + float(d.get("Head Length", 0.3))
        width = max(float(d.get("Head Radius", 0.1)), float(d.get("Shaft Radius", 0.05)))
        p = poses[body]
        u, v = project(p["x"], p["y"])
        c, s = math.cos(p["yaw"]), math.sin(p["yaw"])
        # along / across the body's heading, in m, of every pixel
        along = ((xs - u) * c - (ys - v) * s) / scale
        across = ((xs - u) * s + (ys - v) * c) / scale
        near = inside & (along >= -0.15) & (along <= length + 0.1) & (np.abs(across) <= width + 0.05)
        goal = sphere_of(colour)
        facts[body + "_goal_pixels"] = int((of_colour(img, colour) & goal).sum())
        mask = of_colour(img, colour) & near & ~goal
        n = int(mask.sum())
        fact = {"pixels": n, "projected": (round(u, 1), round(v, 1))}
        facts[body] = fact
        if n < 30:
            problems.append("{}: {} pixels of {} near its pose (projected at {:.0f}, {:.0f})"
                            .format(body, n, colour, u, v))
            continue
        a, t = along[mask], across[mask]
        fact.update(tail=round(float(a.min()), 3), tip=round(float(a.max()), 3),
                    centroid=(round(float(a.mean()), 3), round(float(t.mean()), 3)))
        # the arrow runs from the pose (tail) to its tip `length` ahead (the goal sphere's
        # pixels left out: at the drone's pose they hide the first 0.06 m of its arrow)
        if a.max() < 0.8 * length:
            problems.append("{}: its colour reaches {:.2f} m ahead of the pose, not the arrow's "
                            "tip ({:.2f} m)".format(body, a.max(), length))
        if a.min() > 0.1:
            problems.append("{}: its colour starts {:.2f} m ahead of the pose, not at it"
                            .format(body, a.min()))
        if not (0.1 * length <= a.mean() <= 0.7 * length and abs(t.mean()) <= 0.04):
            problems.append("{}: the centroid of its colour is {:.2f} m along, {:.2f} m across "
                            "its heading from the pose, not on the arrow".format(body, a.mean(), t.mean()))
    # the desired formation: the monitor's black line through the desired points (the
    # goal spheres share the bodies' colours and lie under them once formed)
    black = (img.astype(int).max(axis=-1) <= 20) & inside
    if line["rgba"][:3] != [0.0, 0.0, 0.0]:
        problems.append("the desired formation's line is not black: {}".format(line["rgba"]))
    missing = []
    for p, q in zip(line["points"], line["points"][1:]):
        for f in (0.35, 0.5, 0.65):
            u, v = project(p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1]))
            iu, iv = int(round(u)), int(round(v))
            if not black[max(iv - 3, 0):iv + 4, max(iu - 3, 0):iu + 4].any():
                missing.append((round(u), round(v)))
    facts["desired_line_missing_at"] = missing
    if missing:
        problems.append("the desired formation's line is not drawn at {}".format(missing))
    for body, name in BODIES.items():
        if facts.get(body + "_goal_pixels", 0) < 10:
            problems.append("{}'s goal sphere is not drawn".format(body))
    # rviz's status, as its Displays panel shows it (left of the render panel)
    left = img[:, :x0]
    counts = {level: int((left == colour).all(axis=-1).sum())
              for level, colour in (("error", STATUS_ERROR), ("warn", STATUS_WARN),
                                    ("ok", DISPLAY_OK))}
    facts["status_pixels"] = counts
    facts["status"] = "Error" if counts["error"] >= 5 else "Warn" if counts["warn"] >= 5 else "Ok"
    if counts["ok"] + counts["warn"] + counts["error"] < 50:
        problems.append("rviz's Displays panel is not readable in the screenshot")
    if facts["status"] == "Error":
        problems.append("rviz's Displays panel shows an error ({} pixels of its error colour)"
                        .format(counts["error"]))
    return problems, facts


def look_until_drawn(env, png_dir, poses, markers, deadline_s, started, config=None,
                     done=lambda problems: not problems, want_ok=False):
    """Screenshots of the whole screen until ``done(problems)`` (by default: the look finds
    nothing wrong) and, with ``want_ok``, rviz's global status reads Ok (a transient Warn
    while the first transforms arrive is looked at again), or the deadline; returns
    (problems, facts, png, times) of the last one."""
    end = time.time() + deadline_s
    times = {}
    k = 0
    while True:
        k += 1
        png = os.path.join(str(png_dir), "screen.png")
        subprocess.run(["import", "-window", "root", png], env=env, check=True, timeout=60)
        problems, facts = look(png, poses, markers, config)
        if "panel" in facts and "first_frame" not in times:
            times["first_frame"] = time.time() - started
        if (done(problems) and (not want_ok or facts.get("status") == "Ok")) \
                or time.time() > end:
            times["looked"] = time.time() - started
            times["screenshots"] = k
            return problems, facts, png, times


def crop_panel(png, facts, out):
    from PIL import Image
    Image.open(png).crop(facts["panel"]).save(out)


RVIZ_DIED = re.compile(r"\[rviz-\d+\] process has died \[pid \d+, exit code (-?\d+)")
ATTEMPTS = 3
#: rviz's exit code when it died of a segmentation fault (roslaunch: -11; a shell: 139)
SEGFAULT = (-11, 139)
#: s of wall time from the launch within which a segmentation fault of rviz counts as one
#: while it starts (seen at 1.5 s under the CPU hog); later, it is a failure
STARTING = 30.0


def crashed_while_starting(died, started):
    """Whether rviz's death (its exit code, or None), found just now, is a segmentation
    fault while it started (the launch at ``started``, wall time)."""
    return died in SEGFAULT and time.time() - started < STARTING


def retrying_rviz_starts(start):
    """``start(attempt)`` until it returns something other than None (None: rviz died of a
    segmentation fault while it started), at most ATTEMPTS times; each crash is said."""
    crashes = []
    for attempt in range(1, ATTEMPTS + 1):
        result = start(attempt)
        if result is not None:
            if crashes:
                print("rviz died while starting in {} of {} starts; the last start went "
                      "through".format(len(crashes), attempt))
            return result
        crashes.append(attempt)
        print("rviz died while starting (attempt {} of {}): trying again".format(attempt,
                                                                                ATTEMPTS))
    pytest.fail("rviz died while starting in each of {} attempts".format(ATTEMPTS))


def run_probe(args, env, launch_log, timeout):
    """The probe, ended early when rviz has died (roslaunch says so in its log): returns
    (exit status, output, rviz's exit code or None)."""
    proc = subprocess.Popen([sys.executable, PROBE] + args, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, universal_newlines=True)
    end = time.time() + timeout
    died = None
    while proc.poll() is None and time.time() < end:
        found = RVIZ_DIED.search(open(str(launch_log), errors="replace").read())
        if found:
            died = int(found.group(1))
            break
        time.sleep(0.2)   # polling a condition (a log line, the probe's end), with a deadline
    if proc.poll() is None:
        proc.kill()
    out = proc.communicate()[0]
    return proc.returncode, out, died


def show_replay(ros_env, sim_bag, tmp_path, config_path=RVIZ_CONFIG, config=None,
                done=lambda problems: not problems):
    """replay.launch with rviz under Xvfb, from 1 s after t-bar (the formation formed), the
    player paused once 1 s of the bag has reached rviz; then the look. rviz 1.14 on Mesa's
    llvmpipe under Xvfb now and then dies of a segmentation fault while it starts (once in
    about 20 starts here, before it had drawn anything): such a start (within STARTING s
    of the launch) is tried again, at most ATTEMPTS times, and said; any other failure
    fails at once."""
    need_tools()
    return retrying_rviz_starts(lambda attempt: show_replay_once(
        ros_env, sim_bag, tmp_path / "attempt{}".format(attempt), config_path, config, done))


def show_replay_once(ros_env, sim_bag, tmp_path, config_path, config, done):
    tmp_path.mkdir(parents=True, exist_ok=True)
    start = math.ceil(sim_bag["analyze"]["t_bar"] + 1.0)   # s into the bag
    with xvfb() as disp:
        env, port = graph_env(ros_env, tmp_path, disp)
        out = tmp_path / "fleet.json"
        log = tmp_path / "replay.log"
        args = ["bag:=" + sim_bag["bag"], "scenario:=" + sim_bag["scenario"], "rviz:=true",
                "rviz_config:=" + str(config_path), "pause:=true", "start:={}".format(start)]
        shown = [display(config or rviz_config(), n)["Topic"] for n in BODIES.values()]
        started = time.time()
        with launched(REPLAY, args, env, port, log):
            rc, text, died = run_probe(["fleet", str(out), "300", "1.0"] + shown, env, log, 400)
            if crashed_while_starting(died, started):
                print(tail(log, 5))
                return None
            assert rc == 0, text + tail(log)
            seen = json.load(open(str(out)))
            problems, facts, png, times = look_until_drawn(env, tmp_path, seen["poses"],
                                                           seen["markers"],
                                                           120.0, started, config, done)
        errors = rviz_log_errors(env["ROS_HOME"])
    if "panel" in facts:
        crop_panel(png, facts, str(tmp_path / "render_panel.png"))
    print("rviz: first frame {:.1f} s after the launch, looked at {:.1f} s ({} screenshots); "
          "{}".format(times.get("first_frame", float("nan")), times["looked"],
                      times["screenshots"], json.dumps(facts)))
    print("screenshot: {}".format(png))
    return problems, facts, errors


def test_rviz_draws_the_fleet(ros_env, sim_bag, tmp_path):
    need_tools()
    config = rviz_config()
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "world"
    view = manager["Views"]["Current"]
    assert (view["Class"], float(view["Scale"]), float(view["X"]), float(view["Y"])) == \
        ("rviz/TopDownOrtho", 120.0, 0.0, 0.0)
    assert [rgb(display(config, n)["Color"]) for n in BODIES.values()] == \
        [(255, 0, 0), (0, 0, 255), (0, 153, 0)]
    assert display(config, "Formation")["Marker Topic"] == "/formation/markers"
    problems, facts, errors = show_replay(ros_env, sim_bag, tmp_path)
    assert not problems, "\n".join(problems)
    from airground_formation.study.figures import desired_points
    from airground_formation.study.scenario import load_scenario
    want = desired_points(load_scenario(sim_bag["scenario"]).target)
    assert [v for p in facts["desired_line"] for v in p] == \
        pytest.approx([v for p in want for v in p])
    assert not errors, "rviz logged errors:\n" + "\n".join(errors)


def test_the_rviz_check_sees_a_missing_body(ros_env, sim_bag, tmp_path):
    """G1's Pose display on a topic that nobody publishes (as if G1's pose were remapped
    away): the look must find G1 missing, and the drone and G2 still there."""
    need_tools()
    config = rviz_config()
    display(config, "G1")["Topic"] = "/rviz_test/nowhere/pose"
    path = tmp_path / "g1_away.rviz"
    path.write_text(yaml.safe_dump(config, default_flow_style=False))
    # looked at until all that is wrong is G1 (rviz has drawn the rest): it cannot appear
    problems, facts, _ = show_replay(ros_env, sim_bag, tmp_path, path, config,
                                     done=lambda problems: problems and all(
                                         p.startswith("g1:") for p in problems))
    assert problems, "the look found nothing wrong with G1 not drawn"
    assert all(p.startswith("g1:") for p in problems), problems
    assert facts["drone"]["pixels"] >= 30 and facts["g2"]["pixels"] >= 30, facts


# ---------------------------------------------------------------- the live graph

def run_live_rviz_check(ros_env, tmp_path, scenario="triangle_top", rate=3.0,
                        command_port=7410, mocap_port=7411, require_ok=True,
                        natnet_ports=(1510, 1511)):
    """The same look at the live graph: sim.launch rviz:=true under Xvfb (the stub, the
    relay, the controllers); once the monitor reports the formation held for 2 s, the poses
    rviz was last sent and a screenshot. Asserts every body drawn where its pose projects,
    the desired formation drawn, no error in rviz's Displays panel or log, and with
    ``require_ok`` a global status Ok (the relay's TF makes the fixed frame known).
    Not collected by pytest (it uses the stub's fixed ports by default); call it from a
    test or from Python with the ``ros_env`` of test/integration/conftest.py. rviz dying
    of a segmentation fault while it starts (Mesa's llvmpipe, as in show_replay: within
    STARTING s of the launch) is tried again, at most ATTEMPTS times, and said; any other
    failure fails at once."""
    need_tools()
    problems, facts, png, times, errors = retrying_rviz_starts(
        lambda attempt: _live_rviz_once(ros_env, tmp_path / "attempt{}".format(attempt),
                                        scenario, rate, command_port, mocap_port,
                                        natnet_ports, require_ok))
    print("live rviz: {} {}; screenshot {}".format(json.dumps(times), json.dumps(facts), png))
    assert not problems, "\n".join(problems)
    assert not errors, "rviz logged errors:\n" + "\n".join(errors)
    if require_ok:
        assert facts["status"] == "Ok", facts["status_pixels"]
    return facts


def _live_rviz_once(ros_env, tmp_path, scenario, rate, command_port, mocap_port,
                    natnet_ports, require_ok):
    """One start of run_live_rviz_check's graph: (problems, facts, png, times, errors), or
    None when rviz died of a segmentation fault while it started."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    with xvfb() as disp:
        env, port = graph_env(ros_env, tmp_path, disp)
        out = tmp_path / "live.json"
        args = ["scenario:=" + scenario, "rate:={}".format(rate), "rviz:=true",
                "command_port:={}".format(command_port), "mocap_port:={}".format(mocap_port),
                "natnet_command_port:={}".format(natnet_ports[0]),
                "natnet_data_port:={}".format(natnet_ports[1])]
        started = time.time()
        with launched(SIM, args, env, port, tmp_path / "sim.log"):
            rc, text, died = run_probe(["live", str(out), "180", "2.0"], env,
                                       tmp_path / "sim.log", 240)
            if crashed_while_starting(died, started):
                print(tail(tmp_path / "sim.log", 5))
                return None
            assert died is None, "rviz died (exit code {})\n{}".format(died, tail(tmp_path / "sim.log"))
            assert rc == 0, text + tail(tmp_path / "sim.log")
            seen = json.load(open(str(out)))
            problems, facts, png, times = look_until_drawn(env, tmp_path, seen["poses"],
                                                           seen["markers"], 60.0, started,
                                                           want_ok=require_ok)
        errors = rviz_log_errors(env["ROS_HOME"])
    return problems, facts, png, times, errors


def run_live_tf_check(ros_env, tmp_path, scenario="triangle_top", command_port=7410,
                      mocap_port=7411):
    """sim.launch (no rviz): a tf2_ros Buffer and TransformListener look up world -> drone,
    g1, g2 at the stamp of a pose of each body, which must be that pose (the relay's
    ~broadcast_tf, as vrpn_client_ros: one transform per fresh pose, child frame the
    body's name). Not collected by pytest, as run_live_rviz_check."""
    env, port = graph_env(ros_env, tmp_path)
    out = tmp_path / "tf.json"
    args = ["scenario:=" + scenario, "command_port:={}".format(command_port),
            "mocap_port:={}".format(mocap_port)]
    with launched(SIM, args, env, port, tmp_path / "sim.log"):
        probe = subprocess.run([sys.executable, PROBE, "tf", str(out), "300"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               universal_newlines=True, timeout=400)
    assert probe.returncode == 0, probe.stdout + tail(tmp_path / "sim.log")
    seen = json.load(open(str(out)))
    for body in BODIES:
        got = seen[body]
        assert "error" not in got, (body, got["error"])
        assert (got["parent"], got["child"]) == ("world", body), got
        assert got["tf"] == pytest.approx(got["pose"], abs=1e-6), (body, got)
    return seen


def test_rviz_draws_the_live_graph(ros_env, tmp_path):
    """sim.launch rviz:=true (ports of its own): once the formation has held 2 s, rviz draws
    every body where its pose projects and the desired formation, logs no error, and its
    global status is Ok (the relay's TF makes the fixed frame world known)."""
    # exp_triangle_top (experimental gains: formed in about 5 s) at rate 1, where the live
    # graph was measured faithful under load (docs/reliability.md): the test looks at rviz,
    # not at the loop's speed
    run_live_rviz_check(ros_env, tmp_path, scenario="exp_triangle_top", rate=1.0,
                        command_port=7710, mocap_port=7711, natnet_ports=(7712, 7713),
                        require_ok=True)
