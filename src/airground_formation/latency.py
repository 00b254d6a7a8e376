"""The command link's delay (s of simulated time), written ``S`` (every body) or
``BODY=S,...`` (a body left out: 0): the stub's ``--command-latency`` (the delay it puts on
every command) and the ground controllers' ``~command_latency`` (the delay their guard
allows for, core/guard.py:delay_clearance) take the same text, as sim.launch's
``command_latency:=`` gives both.

Shared by every layer (the standard library only).
"""

import math

from airground_formation.errors import AirGroundError

#: The longest command latency taken (s of simulated time), as the stub's --latency's bound.
MAX_COMMAND_LATENCY = 1.0


def command_latencies(text: str, starts, scenario_name: str, option: str = "--command-latency"):
    """``S`` (every body) or ``BODY=S,...`` (a body left out: 0) over the bodies ``starts``
    (any collection of names) as ((body, s), ...) in name order, the bodies with a delay
    only; a bad value is an AirGroundError naming ``option``."""
    def seconds(item, value):
        try:
            out = float(value)
        except ValueError:
            out = math.nan
        if not (math.isfinite(out) and 0 <= out <= MAX_COMMAND_LATENCY):
            raise AirGroundError(option + " {}: {!r}: need seconds in 0..{:g} (S, or "
                                 "BODY=S,... over {})".format(text, item, MAX_COMMAND_LATENCY,
                                                              ", ".join(sorted(starts))))
        return out
    text = text.strip()
    if "=" not in text:
        value = seconds(text, text)
        return tuple((body, value) for body in sorted(starts) if value > 0)
    mapping = {}
    for item in text.split(","):
        body, _, value = item.partition("=")
        body = body.strip()
        if body not in starts:
            raise AirGroundError(option + " {}: no body {!r} in scenario {} (bodies: "
                                 "{})".format(text, body, scenario_name,
                                              ", ".join(sorted(starts))))
        if body in mapping:
            raise AirGroundError(option + " {}: {} given twice".format(text, body))
        mapping[body] = seconds(item, value)
    return tuple((body, mapping[body]) for body in sorted(mapping) if mapping[body] > 0)


def latency_of(text: str, body: str, bodies, scenario_name: str,
               option: str = "~command_latency") -> float:
    """The delay (s) of ``body`` in ``text`` (:func:`command_latencies`; 0 when it is not
    named)."""
    return dict(command_latencies(text, bodies, scenario_name, option)).get(body, 0.0)
