"""The settling time t-bar of (33) on sampled error series."""

from typing import Optional, Sequence

import numpy as np


def within(errors, eps: float):
    """The inequality of (33) at each sample: every |error| < eps (NaN: not within).

    ``errors``: ``[..., m]``; returns a boolean array of shape ``[...]``."""
    return np.all(np.abs(np.asarray(errors, dtype=float)) < eps, axis=-1)


def settling_index(errors, eps: float):
    """Index of the first sample after which every |error| stays below eps.

    ``errors``: ``[..., N, m]`` (N samples of m errors, leading batch axes).
    Returns an integer array of shape ``[...]``: the index k such that
    |e_j(t_i)| < eps for all i >= k and all j, or -1 when the last sample is
    not settled (never settled within the series). A NaN error counts as not
    settled.
    """
    errors = np.asarray(errors, dtype=float)
    if errors.ndim < 2:
        raise ValueError("errors must have shape [..., N, m], got {}".format(errors.shape))
    n = errors.shape[-2]
    if n == 0:
        raise ValueError("errors has no samples")
    bad = ~within(errors, eps)  # [..., N]; NaN compares False: not settled
    # last bad sample: index from the end of the first True in the reversed array
    rev = bad[..., ::-1]
    any_bad = np.any(bad, axis=-1)
    last_bad = n - 1 - np.argmax(rev, axis=-1)
    idx = np.where(any_bad, last_bad + 1, 0)
    return np.where(idx >= n, -1, idx)


def settling_time(times: Sequence[float], errors, eps: float, columns=None) -> Optional[float]:
    """t-bar of (33) for one series: the first time after which all |errors| < eps.

    ``times``: N sample times (s); ``errors``: ``[N, m]``; ``columns``: the
    subset of error columns to use (t-bar_1 and t-bar_2 of the paper use the
    G1 and G2 errors alone). Returns None when the errors never settle within
    the series, ``times[0]`` when they are settled from the start.
    """
    times = np.asarray(times, dtype=float)
    errors = np.asarray(errors, dtype=float)
    if errors.ndim != 2 or errors.shape[0] != times.shape[0]:
        raise ValueError("errors must be [N, m] with N = len(times)")
    if columns is not None:
        errors = errors[:, list(columns)]
    k = int(settling_index(errors, eps))
    return None if k < 0 else float(times[k])


class SettledStretch:
    """t-bar as it evolves: the start of the current stretch of settled samples (33),
    fed one sample (:meth:`update`) or a batch (:meth:`add`) at a time, in time order.

    ``since`` is None while the newest sample is not settled. The formation monitor, the
    simulated bags' FormationError fields and the streaming bag analysis all use it.
    """

    def __init__(self, eps: float) -> None:
        self.eps = eps
        self.since = None  # type: Optional[float]
        self._waiting = True  # the next settled sample starts a stretch

    def update(self, t: float, errors) -> Optional[float]:
        """One sample at time ``t``; returns ``since``."""
        if bool(within(errors, self.eps)):
            if self._waiting:
                self.since, self._waiting = float(t), False
        else:
            self.interrupt()
        return self.since

    def add(self, times, errors, breaks=None) -> Optional[float]:
        """A batch ``[N]`` times, ``[N, m]`` errors, through :func:`settling_index`;
        ``breaks`` ``[N]`` bool: the stretch ends before each sample where it is true
        (no sample for too long before it), and may start again at that sample."""
        if not len(times):
            return self.since
        if breaks is not None and np.any(breaks):
            cuts = np.flatnonzero(np.asarray(breaks, dtype=bool))
            bounds = [0] + [int(c) for c in cuts] + [len(times)]
            errors = np.asarray(errors, dtype=float)
            for a, b in zip(bounds[:-1], bounds[1:]):
                if a in cuts:
                    self.interrupt()
                if b > a:
                    self.add(times[a:b], errors[a:b])
            return self.since
        k = int(settling_index(errors, self.eps))
        if k < 0:                      # the batch ends unsettled
            self.interrupt()
        elif k > 0 or self._waiting:   # a stretch starts inside the batch (or at its start)
            self.since, self._waiting = float(times[k]), False
        return self.since

    def interrupt(self) -> None:
        """End the current stretch (an unsettled sample, or no sample at all)."""
        self.since, self._waiting = None, True
