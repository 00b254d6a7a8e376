"""The drone's end (``drone-link --backend fake``) as a real process, driven from the
bridge's RobotLink over TCP on 127.0.0.1 (the harness of test_jetbot: ``--listen
127.0.0.1:0``, waits on the process's output lines with deadlines, lower bounds only on
time). Each JSON line is {"t", "roll", "pitch", "mode"}."""

import signal
import time

import pytest

from airground_formation.station import protocol as proto

from test_jetbot import DEADLINE, connect, hard_close, start_driver  # noqa: F401 (fixture)


def attitude(driver, link, roll, pitch):
    start = driver.count()
    assert link.send_attitude(time.monotonic(), roll, pitch)
    return driver.wait_motor(start)[1]


WATCHDOG, LAND_AFTER = 0.25, 1.0
#: take-offs tried: the next one after the drone landed between two of the test's commands
ATTEMPTS = 5


def next_set_point(driver, link, prev, roll, pitch):
    """Send a set point after ``prev``, the (index, line) of the last command the driver
    took; the (index, line) of the line it produces, or None when the drone landed before
    it arrived (then it is ignored: no line). The lines in between are checked: the test
    thread may be late with its command, and the driver hovers only after WATCHDOG s
    without one and lands after LAND_AFTER s of hover, by its own clock."""
    index, last = prev
    assert link.send_attitude(time.monotonic(), roll, pitch)
    hover = None
    while True:
        index, line = driver.wait_motor(index + 1)
        if line["mode"] == "hover" and hover is None:
            assert (line["roll"], line["pitch"]) == (0.0, 0.0)
            assert line["t"] - last["t"] >= WATCHDOG - 1e-3
            hover = line
        elif line["mode"] == "landing" and hover is not None:
            assert (line["roll"], line["pitch"]) == (0.0, 0.0)
            assert line["t"] - hover["t"] >= LAND_AFTER - 1e-3
            return None
        else:
            return index, line


def test_set_points_pass_clipped_then_the_watchdog_hovers_and_lands(start_driver):
    driver = start_driver("--watchdog", str(WATCHDOG), "--land-after", str(LAND_AFTER),
                          command="drone-link")
    link = connect(driver, body="drone")
    mark = driver.err_count()
    for _ in range(ATTEMPTS):
        start = driver.count()
        assert link.send_mode(time.monotonic(), proto.DroneMode.TAKE_OFF)
        took_off = driver.wait_motor(start)
        assert (took_off[1]["roll"], took_off[1]["pitch"], took_off[1]["mode"]) == (
            0.0, 0.0, "flying")
        first = next_set_point(driver, link, took_off, 0.1, -0.2)
        if first is None:
            continue
        assert (first[1]["roll"], first[1]["pitch"], first[1]["mode"]) == (0.1, -0.2, "flying")
        last = next_set_point(driver, link, first, 0.6, -1.0)   # beyond the tilt limit
        if last is not None:
            break
    else:
        pytest.fail("the drone landed between two commands in each of {} take-offs (the test "
                    "thread stalled {} s each time)".format(ATTEMPTS, WATCHDOG + LAND_AFTER))
    index, got = last
    assert (got["roll"], got["pitch"], got["mode"]) == (0.35, -0.35, "flying")   # 0.35 rad
    _, hover = driver.wait_motor(index + 1)   # no more commands: the watchdog's turn
    assert (hover["roll"], hover["pitch"], hover["mode"]) == (0.0, 0.0, "hover")
    assert hover["t"] - got["t"] >= WATCHDOG - 1e-3
    _, land = driver.wait_motor(index + 2)
    assert land["mode"] == "landing" and land["t"] - hover["t"] >= LAND_AFTER - 1e-3
    # the hovers were the watchdog's, the link stayed up (a hover when it goes down is not
    # one); the status line comes once a second
    driver.wait_err(r"watchdog stops [1-9]\d*, link-loss stops 0,", start=mark)
    assert link.send_attitude(time.monotonic(), 0.1, 0.1)   # landing: ignored, no line
    assert link.send_mode(time.monotonic(), proto.DroneMode.TAKE_OFF)
    _, line = driver.wait_motor(index + 3)   # the next line is the take-off's, level
    assert (line["roll"], line["pitch"], line["mode"]) == (0.0, 0.0, "flying")
    assert driver.terminate() == 0   # a flying drone lands at exit
    last = driver.lines()[-1]
    assert (last["roll"], last["pitch"], last["mode"]) == (0.0, 0.0, "landing")
    link.close()


def test_modes_take_off_land_and_emergency(start_driver):
    driver = start_driver("--watchdog", "30", command="drone-link")
    link = connect(driver, body="drone")
    start = driver.count()
    assert link.send_attitude(time.monotonic(), 0.2, 0.0)   # landed: ignored, no line
    assert link.send_mode(time.monotonic(), proto.DroneMode.TAKE_OFF)
    _, line = driver.wait_motor(start)
    assert line["mode"] == "flying" and line["roll"] == 0.0
    got = attitude(driver, link, -0.05, 0.07)
    assert (got["roll"], got["pitch"], got["mode"]) == (-0.05, 0.07, "flying")
    start = driver.count()
    assert link.send_mode(time.monotonic(), proto.DroneMode.LAND)
    assert driver.wait_motor(start)[1]["mode"] == "landing"
    start = driver.count()
    assert link.send_mode(time.monotonic(), proto.DroneMode.EMERGENCY)
    assert driver.wait_motor(start)[1]["mode"] == "emergency"
    link.close()


def test_a_killed_bridge_makes_it_hover_and_a_signal_lands_it(start_driver):
    driver = start_driver("--start", "flying", "--watchdog", "30", "--land-after", "30",
                          command="drone-link")
    link = connect(driver, body="drone")
    assert attitude(driver, link, 0.1, 0.1)["mode"] == "flying"
    start, mark = driver.count(), driver.err_count()
    hard_close(link.sock)
    _, hover = driver.wait_motor(start)
    assert hover["mode"] == "hover" and hover["roll"] == hover["pitch"] == 0.0
    driver.wait_err(r"drone link down", start=mark)
    again = connect(driver, body="drone")   # a new link flies it again
    assert attitude(driver, again, -0.1, 0.0)["mode"] == "flying"
    assert driver.terminate(signal.SIGINT) == 0
    last = driver.lines()[-1]
    assert last["mode"] == "landing" and last["roll"] == last["pitch"] == 0.0
    again.close()


def test_a_unicycle_command_on_the_drone_link_is_unexpected(start_driver):
    driver = start_driver("--start", "flying", "--watchdog", "30", command="drone-link")
    link = connect(driver, body="drone")
    assert link.send_twist(time.monotonic(), 0.3, 0.0)
    got = attitude(driver, link, 0.02, 0.03)
    assert driver.count() == 1 and got["roll"] == 0.02
    driver.wait_err(r"unexpected 1,")
    link.close()
