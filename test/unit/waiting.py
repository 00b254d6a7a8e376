"""Waiting in the unit tests: a deadline on a condition, never a verdict by itself."""

import threading
import time


def wait_for(cond, timeout, what, step=None):
    """Call ``step`` (when given), then check ``cond``, every 2 ms, until ``cond()`` holds;
    fail after ``timeout`` s of wall time. The timeout is a generous deadline for a busy
    machine: what a test asserts is checked after the wait, on what the components
    recorded, not on how long the wait took."""
    deadline = time.monotonic() + timeout
    while True:
        if step is not None:
            step()
        if cond():
            return
        if time.monotonic() > deadline:
            raise AssertionError("timed out after {} s waiting for {}".format(timeout, what))
        threading.Event().wait(0.002)
