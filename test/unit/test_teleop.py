"""Teleop cores: teleop_twist_keyboard's layout with a key timeout; joystick dead-man."""

import pytest

from airground_formation.jammer.teleop import JoyTeleop, KeyboardTeleop


def test_keyboard_layout_scaling_and_timeout():
    k = KeyboardTeleop(speed=0.3, turn=0.5, max_speed=0.5, max_turn=0.5, key_timeout=0.5)
    assert k.command(0.0) == (0.0, 0.0)
    k.key("u", 1.0)
    assert k.command(1.1) == (0.3, 0.5)
    assert k.command(1.6) == (0.0, 0.0)          # released: stops after the key timeout
    k.key(".", 2.0)
    assert k.command(2.0) == (-0.3, 0.5)
    assert "0.33" in k.key("q", 2.1)
    assert k.command(2.2) == pytest.approx((-0.33, 0.5))  # turn capped at max_turn
    for _ in range(20):
        k.key("w", 2.3)
    assert k.speed == 0.5                         # capped at max_speed
    k.key("k", 2.4)
    assert k.command(2.4) == (0.0, 0.0)
    k.key("?", 2.5)                               # unknown keys change nothing
    assert k.command(2.5) == (0.0, 0.0)
    with pytest.raises(ValueError):
        KeyboardTeleop(key_timeout=0.0)


def test_joystick_dead_man_and_mapping():
    j = JoyTeleop(enable_button=4, axis_linear=1, axis_angular=3, scale_linear=0.4,
                  scale_angular=0.8)
    assert j.joy([0.0, 1.0, 0.0, 0.5], [0, 0, 0, 0, 0]) is None        # not held: nothing
    assert j.joy([0.0, 1.0, 0.0, -0.5], [0, 0, 0, 0, 1]) == (0.4, -0.4)
    assert j.joy([0.0, float("nan"), 0.0, 2.0], [0, 0, 0, 0, 1]) == (0.0, 0.8)
    assert j.joy([0.0, 1.0, 0.0, 0.5], [0, 0, 0, 0, 0]) == (0.0, 0.0)  # released: one zero
    assert j.joy([0.0, 1.0, 0.0, 0.5], [0, 0, 0, 0, 0]) is None
    assert j.joy([0.0], [0]) is None                                     # short messages
    with pytest.raises(ValueError):
        JoyTeleop(enable_button=-1)
