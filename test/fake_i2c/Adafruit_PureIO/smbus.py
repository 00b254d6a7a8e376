"""A fake I2C bus in place of ``Adafruit_PureIO.smbus`` (which opens /dev/i2c-N): the
JetBot's motor HAT, a PCA9685 PWM chip at 0x60, as registers in memory, with writes that
fail when the test says so. Adafruit_GPIO.I2C.Device, which Adafruit_MotorHAT and so
NVIDIA's jetbot package use, imports ``Adafruit_PureIO.smbus.SMBus`` and calls the
methods below: everything above this module is the real code.

Configured from the environment of the process:

* ``FAKE_I2C_DEVICES``: the addresses that answer, comma-separated (``0x60``; empty:
  none, every transfer fails with errno 121 as on a bus without the HAT).
* ``FAKE_I2C_RULES``: a JSON list of fault rules in force from the start.
* ``FAKE_I2C_CONTROL=stdin``: a thread reads one JSON object per line on standard input,
  a fault rule or ``{"heal": true}`` (every rule removed), and acknowledges each with an
  ``armed`` event once it is in force.

A fault rule: ``{"fail": N}`` (the next N transfers fail; ``"all"``: every one, until
healed), ``"errno"`` (121, EREMOTEIO, "Remote I/O error", by default), ``"skip"`` (let
that many matching transfers through first), ``"when"``: ``"any"`` (the default) or
``"power_up"`` (only a write that would raise the PWM duty of one of the motors' power
channels, so that stopping and releasing the motors still works), ``"channels"`` (only
writes to those PWM channels' registers).

Every event is one JSON line on standard output (the driver's own output goes to standard
error with the jetbot back end), flushed at once:

* ``{"i2c": "write", "n", "t", "bus", "addr", "reg", "value", "ok", "errno"}`` per write
  (and ``"read"`` per read);
* ``{"i2c": "motors", "n", "t", "left", "right", "hat_left", "hat_right",
  "released_left", "released_right"}`` whenever what the motors get changes: ``left`` and
  ``right`` as the Waveshare JetBot board drives them (PWM channels 1-0 and 2-3, the
  duty of the first minus the second), ``hat_*`` as Adafruit's Motor HAT does (motor 1:
  PWM 8, IN1 10, IN2 9; motor 2: PWM 13, IN1 11, IN2 12; signed as jetbot's motor.py
  commands them: positive = Adafruit's BACKWARD), ``released_*`` when both boards leave
  the motor unpowered and free (Adafruit's IN1 and IN2 off, Waveshare's channels at 0);
* ``{"i2c": "armed", ...}`` and ``{"i2c": "healed"}`` for the control lines.
"""

import copy
import errno as errno_module
import json
import os
import sys
import threading
import time

EREMOTEIO = errno_module.EREMOTEIO if hasattr(errno_module, "EREMOTEIO") else 121

#: PWM channels that power a motor: Waveshare's inputs 0-3, Adafruit's PWM pins 8 and 13.
POWER_CHANNELS = (0, 1, 2, 3, 8, 13)
#: (PWM, IN1, IN2) of Adafruit's motors 1 and 2; Waveshare's (ina, inb) of the same.
HAT_PINS = {"left": (8, 10, 9), "right": (13, 11, 12)}
WAVESHARE_PINS = {"left": (1, 0), "right": (2, 3)}

MODE1, PRESCALE, LED0_ON_L, ALL_LED_ON_L = 0x00, 0xFE, 0x06, 0xFA

_lock = threading.RLock()
_chips = {}      # (bus, addr) -> register list
_rules = []      # active fault rules (dicts with a "left" count or None for "all")
_count = [0]     # transfers so far
_motors = [None]
_control = [None]


def _emit(**event):
    line = json.dumps(event, sort_keys=True) + "\n"
    try:
        os.write(1, line.encode("utf-8"))
    except OSError:
        pass


def _devices():
    text = os.environ.get("FAKE_I2C_DEVICES", "0x60")
    return {int(part, 0) for part in text.split(",") if part.strip()}


def _new_chip():
    regs = [0] * 256
    regs[MODE1] = 0x11            # SLEEP | ALLCALL, the PCA9685's power-on state
    regs[PRESCALE] = 0x1E
    for channel in range(16):     # every output off at power-on (LEDn_OFF_H full off)
        regs[LED0_ON_L + 4 * channel + 3] = 0x10
    return regs


def duty(regs, channel):
    base = LED0_ON_L + 4 * channel
    on = regs[base] | (regs[base + 1] & 0x0F) << 8
    off = regs[base + 2] | (regs[base + 3] & 0x0F) << 8
    if regs[base + 3] & 0x10:
        return 0.0
    if regs[base + 1] & 0x10:
        return 1.0
    return ((off - on) % 4096) / 4096.0


def motors(regs):
    """What the two motors get, on either board (see the module's docstring)."""
    state = {}
    for side in ("left", "right"):
        ina, inb = WAVESHARE_PINS[side]
        state[side] = duty(regs, ina) - duty(regs, inb)
        pwm, in1, in2 = HAT_PINS[side]
        d1, d2 = duty(regs, in1), duty(regs, in2)
        if d1 == 0.0 and d2 > 0.0:
            hat = duty(regs, pwm)       # jetbot's positive value: Adafruit's BACKWARD
        elif d2 == 0.0 and d1 > 0.0:
            hat = -duty(regs, pwm)
        else:
            hat = 0.0                   # released (both off) or braked (both on)
        state["hat_" + side] = hat
        state["released_" + side] = (d1 == 0.0 and d2 == 0.0 and duty(regs, ina) == 0.0
                                     and duty(regs, inb) == 0.0)
    return state


def _apply(regs, reg, value):
    if ALL_LED_ON_L <= reg <= ALL_LED_ON_L + 3:
        for channel in range(16):
            regs[LED0_ON_L + 4 * channel + reg - ALL_LED_ON_L] = value
    regs[reg] = value


def _channels_of(reg):
    if LED0_ON_L <= reg < LED0_ON_L + 64:
        return {(reg - LED0_ON_L) // 4}
    if ALL_LED_ON_L <= reg <= ALL_LED_ON_L + 3:
        return set(range(16))
    return set()


def _matches(rule, regs, reg, value, write):
    channels = rule.get("channels")
    if channels is not None and not (write and _channels_of(reg) & set(channels)):
        return False
    if rule.get("when", "any") == "power_up":
        if not write:
            return False
        after = list(regs)
        _apply(after, reg, value)
        return any(duty(after, c) > duty(regs, c) for c in POWER_CHANNELS)
    return True


def _fault(regs, reg, value, write):
    """The errno this transfer fails with, or None; counts the rules down."""
    for rule in list(_rules):
        if not _matches(rule, regs, reg, value, write):
            continue
        if rule["skip"] > 0:
            rule["skip"] -= 1
            continue
        if rule["left"] is not None:
            rule["left"] -= 1
            if rule["left"] <= 0:
                _rules.remove(rule)
        return rule["errno"]
    return None


def add_rule(rule):
    fail = rule.get("fail", 1)
    entry = {"left": None if fail == "all" else int(fail), "errno": int(rule.get("errno", EREMOTEIO)),
             "skip": int(rule.get("skip", 0)), "when": rule.get("when", "any"),
             "channels": rule.get("channels")}
    if entry["when"] not in ("any", "power_up"):
        raise ValueError("when: any or power_up, got {!r}".format(entry["when"]))
    if entry["left"] is not None and entry["left"] <= 0:
        return
    _rules.append(entry)


def _control_thread(stream):
    for line in stream:
        line = line.strip()
        if not line:
            continue
        try:
            command = json.loads(line)
            with _lock:
                if command.get("heal"):
                    del _rules[:]
                    _emit(i2c="healed", n=_count[0], t=time.monotonic())
                else:
                    add_rule(command)
                    _emit(i2c="armed", n=_count[0], t=time.monotonic(), rule=command,
                          rules=len(_rules))
        except (ValueError, TypeError, AttributeError) as exc:
            _emit(i2c="control_error", error=str(exc), line=line)


def _start():
    with _lock:
        if _control[0] is not None:
            return
        _control[0] = True
        for rule in json.loads(os.environ.get("FAKE_I2C_RULES", "[]")):
            add_rule(rule)
        if os.environ.get("FAKE_I2C_CONTROL") == "stdin":
            thread = threading.Thread(target=_control_thread, args=(sys.stdin,), daemon=True,
                                      name="fake-i2c-control")
            thread.start()


class SMBus(object):
    """The subset of Adafruit_PureIO.smbus.SMBus that Adafruit_GPIO.I2C.Device uses."""

    def __init__(self, bus=None):
        _start()
        self._bus = bus
        _emit(i2c="opened", bus=bus, t=time.monotonic())

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _transfer(self, addr, reg, value, write):
        with _lock:
            _count[0] += 1
            n = _count[0]
            key = (self._bus, addr)
            if addr not in _devices():
                code = EREMOTEIO      # nobody acknowledges the address
            else:
                if key not in _chips:
                    _chips[key] = _new_chip()
                code = _fault(_chips[key], reg, value, write)
            event = dict(i2c="write" if write else "read", n=n, t=time.monotonic(),
                         bus=self._bus, addr=addr, reg=reg, value=value, ok=code is None,
                         errno=code)
            if code is not None:
                _emit(**event)
                raise OSError(code, os.strerror(code))
            regs = _chips[key]
            if write:
                _apply(regs, reg, value)
            else:
                event["value"] = value = regs[reg]
            _emit(**event)
            if write:
                state = motors(regs)
                if state != _motors[0]:
                    _motors[0] = copy.deepcopy(state)
                    _emit(i2c="motors", n=n, t=time.monotonic(), **state)
            return value

    def write_byte_data(self, addr, cmd, val):
        self._transfer(addr, cmd & 0xFF, val & 0xFF, True)

    def read_byte_data(self, addr, cmd):
        return self._transfer(addr, cmd & 0xFF, None, False)

    def write_byte(self, addr, val):
        raise NotImplementedError("fake I2C bus: write_byte (a general call) is not modelled")

    def read_byte(self, addr):
        raise NotImplementedError("fake I2C bus: read_byte is not modelled")
