"""Section 5 on the live graph (live/runs.py): one real launch of sim.launch,
recorded and read back. The formation monitor's t-bar (its last /formation/error in the
same bag) is `analyze`'s on the same poses (the bag's, up to the newest sample the
monitor had looked at) to a microsecond, however the machine scheduled the monitor; the
read-back t-bar (from the supervisor's start) is the offline study's within 10 %. A run's
master (roscore: the master and rosout) is started and waited for before roslaunch (whose
own wait, 10 s, a busy CI machine overran); another program's port, or another master, is a
clear error, not a hang or a shared graph."""

import glob
import os
import socket

import pytest

from airground_formation.live.runs import (LiveGraphError, monitor_and_analysis, read_run,
                                          run_live, start_master, stop_process)
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import make_setup, simulate


def test_one_live_run_reads_back_as_the_monitor_saw_it(ros_env, tmp_path):
    run = run_live("exp_triangle_top", 3, 3.0, str(tmp_path), env=ros_env, keep=True)
    assert run.error is None, run
    assert run.returncode == 0 and run.sim_s is not None and run.paced_wall_s is not None
    bags = glob.glob(os.path.join(str(tmp_path), "exp_triangle_top_seed3", "*.bag"))
    assert len(bags) == 1
    both = monitor_and_analysis(bags[0], "exp_triangle_top")
    assert both is not None, "the monitor never reported t-bar"
    monitor, seen = both
    print("monitor t_bar {!r} s, analyze on its samples {!r} s, whole bag {} s".format(
        monitor, seen, run.t_bar))
    assert seen is not None and seen == pytest.approx(monitor, abs=1e-6), (seen, monitor)
    scenario = load_scenario("exp_triangle_top")
    offline = simulate(make_setup(scenario, "ideal"))[0].t_bar
    assert abs(run.t_bar - offline) <= 0.10 * offline, (run.t_bar, offline)
    assert not run.collided and run.min_d12 > 0.26
    assert read_run(bags[0], "exp_triangle_top")["t_bar"] == run.t_bar


def test_a_runs_master_answers_before_roslaunch_and_a_taken_port_is_an_error(ros_env):
    import xmlrpc.client
    from airground_formation.live.runs import _parent_pid
    from airground_formation.ports import free_port
    port = free_port()
    proc = start_master(port, ros_env)
    try:   # its own master answers the master API at once: what roslaunch waits for
        master = xmlrpc.client.ServerProxy("http://127.0.0.1:{}".format(port))
        code, _, pid = master.getPid("/t")
        assert code == 1 and _parent_pid(pid) == proc.pid
        # a second run given the same port does not take the first one's master for its own
        with pytest.raises(LiveGraphError, match=str(port)):
            start_master(port, ros_env, timeout=20.0)
    finally:
        stop_process(proc)
    assert proc.returncode is not None
    # a port some other program listens on: no master answers there, an error naming it
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        with pytest.raises(LiveGraphError, match=str(taken.getsockname()[1])):
            start_master(taken.getsockname()[1], ros_env, timeout=5.0)
