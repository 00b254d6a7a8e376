"""How long the collision guard acted in a recorded run (``analyze``'s guard_active_s)."""

from typing import Optional


#: The controllers publish, with the collision guard on, std_msgs/Bool on these at every
#: control tick: True when the guard changed the paper's command.
GUARD_TOPICS = ("/g1/guard", "/g2/guard")
GUARD_TICK = 0.02  # s, the controllers' period


def guard_active_time(path: str, start: Optional[float] = None,
                      end: Optional[float] = None) -> Optional[float]:
    """Seconds during which the guard of G1 or G2 changed its robot's command (the union
    of their active ticks, GUARD_TICK each), by record time, within the window
    [start, end) in s from the bag's first message; None when the bag has no guard topic
    (the guard was off) or cannot be read for it."""
    from rosbags.rosbag1 import Reader
    ticks = set()
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if c.topic in GUARD_TOPICS]
            if not conns:
                return None
            t0 = reader.start_time * 1e-9
            for _, t_ns, raw in reader.messages(connections=conns):
                t = t_ns * 1e-9 - t0
                inside = (start is None or t >= start) and (end is None or t < end)
                if inside and raw[:1] != b"\0":   # std_msgs/Bool: one byte, True
                    ticks.add(int(round(t / GUARD_TICK)))
    except Exception:  # rosbags cannot read it (a damaged bag): not known
        return None
    return len(ticks) * GUARD_TICK
