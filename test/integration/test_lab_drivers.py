"""A dry run of the lab with the JetBot driver (issue "the robots' end of the links"):
lab.launch's links for g1 and g2 point at two driver processes with the fake back end,
the stub still plays the drone and Optitrack. Each driver must receive the commands the
bridge sends to its body, at the controllers' 50 Hz, and its wheel commands must be their
inverse kinematics.

The commands the bridge sends are the /g1/cmd_vel and /g2/cmd_vel Twists (the bridge
forwards each one as a TWIST frame), read here with ``rostopic echo -p``. Every motor
command a driver wrote is mapped back through the forward kinematics and must be one of
its body's Twists (or the zero of a stop). Waits are on output lines with deadlines."""

import csv
import io
import os
import re
import signal
import subprocess
import sys
import time

from airground_formation.ports import free_port

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "unit"))

from test_jetbot import RADIUS, SEPARATION, WHEEL_SPEED, Driver  # noqa: E402

SCENARIO = "exp_triangle_top"
ROOT = os.path.dirname(os.path.dirname(HERE))
DEADLINE = 60.0
WINDOW = 4.0     # s of driven commands compared


def forward(left, right):
    """(v, omega) of motor commands (left, right) with the driver's default geometry."""
    rim = RADIUS * WHEEL_SPEED
    return (rim * (left + right) / 2.0, rim * (right - left) / SEPARATION)


def _stop(proc, timeout=20.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _twists(text):
    rows = []
    for row in csv.DictReader(io.StringIO(text)):
        try:
            rows.append((float(row["field.linear.x"]), float(row["field.angular.z"])))
        except (KeyError, ValueError):
            continue
    return rows


def test_lab_launch_drives_two_jetbot_drivers(ros_env, tmp_path):
    env = dict(ros_env, PYTHONUNBUFFERED="1")
    master = free_port()
    env["ROS_MASTER_URI"] = "http://127.0.0.1:{}".format(master)
    key = env["AIRGROUND_KEY_FILE"]   # the links signed: the drivers and the bridge share it
    drivers = {b: Driver("--body", b, "--backend", "fake", "--key-file", key)
               for b in ("g1", "g2")}
    procs = []
    try:
        stub_log = open(str(tmp_path / "stub.log"), "w")
        procs.append(subprocess.Popen([sys.executable, "-m", "airground_formation", "stub",
                                       "--scenario", SCENARIO, "--key-file", key], env=env,
                                      stdout=stub_log,
                                      stderr=subprocess.STDOUT))
        launch_log = open(str(tmp_path / "launch.log"), "w")
        procs.append(subprocess.Popen(
            ["roslaunch", "-p", str(master), "airground_formation", "lab.launch",
             "scenario:=" + SCENARIO, "auto_start:=true", "multicast_group:=unicast",
             "key_file:=" + key,
             "g1_peer:=127.0.0.1:{}".format(drivers["g1"].port),
             "g2_peer:=127.0.0.1:{}".format(drivers["g2"].port)],
            env=env, stdout=launch_log, stderr=subprocess.STDOUT))
        files = {b: str(tmp_path / "{}_cmd_vel.csv".format(b)) for b in drivers}
        echoes = {}
        deadline = time.monotonic() + DEADLINE
        while time.monotonic() < deadline and not echoes:   # the master is up
            if subprocess.run(["rostopic", "list"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL).returncode == 0:
                echoes = {b: subprocess.Popen(["rostopic", "echo", "-p",
                                               "/{}/cmd_vel".format(b)], env=env,
                                              stdout=open(files[b], "w"),
                                              stderr=subprocess.DEVNULL)
                          for b in drivers}
            else:
                time.sleep(0.2)
        assert echoes, "no ROS master: " + (tmp_path / "launch.log").read_text()[-3000:]
        procs.extend(echoes.values())
        # the window opens once each echo has a Twist (it is subscribed: every later Twist
        # is in its file) and its driver drives; a few commands more for what was in flight
        starts = {}
        for body, drv in drivers.items():
            drv.wait_motor(0, lambda m: m["left"] != 0.0 or m["right"] != 0.0,
                           timeout=DEADLINE)
            while len(open(files[body]).read().splitlines()) < 2:
                assert time.monotonic() < deadline, "rostopic echo /{}/cmd_vel got nothing" \
                    .format(body)
                time.sleep(0.05)
            index = drv.count() + 5
            starts[body] = drv.wait_motor(index, timeout=DEADLINE)[1]["t"]
        # WINDOW s of driving, seen in the drivers' own output (their clock)
        for body, drv in drivers.items():
            drv.wait_motor(0, lambda m, t0=starts[body]: m["t"] >= t0 + WINDOW,
                           timeout=DEADLINE)
        for proc in procs:
            _stop(proc)
        twists = {b: _twists(open(files[b]).read()) for b in drivers}
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        lines = {b: d.lines() for b, d in drivers.items()}
        for drv in drivers.values():
            drv.terminate()
            drv.kill()
    for body in drivers:
        sent = twists[body]
        assert len(sent) > 100, (body, len(sent), (tmp_path / "launch.log").read_text()[-3000:])
        window = [m for m in lines[body] if starts[body] <= m["t"] < starts[body] + WINDOW]
        moving = [m for m in window if m["left"] != 0.0 or m["right"] != 0.0]
        assert len(moving) > 0.8 * len(window), (body, len(moving), len(window),
                                                  [l for l in drivers[body].err if l][-2:])
        # every motor command is the inverse kinematics of a Twist the bridge sent
        unmatched = []
        for m in window:
            v, w = forward(m["left"], m["right"])
            if not any(abs(v - sv) <= 1e-9 and abs(w - sw) <= 1e-9 for sv, sw in sent):
                unmatched.append((m, v, w))
        assert not unmatched, (body, unmatched[:5], sent[:5])
        # every frame the driver used was signed with the fleet's key, none refused
        assert any(re.search(r"signed [1-9]\d* accepted, 0 unsigned accepted, refused 0 ", l)
                   for l in drivers[body].err if l), (body, drivers[body].err[-3:])
        # at the controllers' 50 Hz: the median interval between motor commands is 20 ms
        gaps = sorted(b["t"] - a["t"] for a, b in zip(window, window[1:]))
        median = gaps[len(gaps) // 2]
        assert 0.015 <= median <= 0.025, (body, median)
        assert len(window) >= 0.5 * WINDOW / 0.02, (body, len(window))
