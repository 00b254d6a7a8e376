"""The mocap relay's logic, without ROS: re-stamp, filter and thin each received pose."""

import math
from typing import Optional, Sequence

from airground_formation.station.tracking import PoseLimits, Sample, StampMapper, TrackedBody


class RelayCore:
    """What the mocap relay does with each received item, without ROS: a pose of a known
    body is re-stamped (the sender's stamp, or moved onto the local clock), filtered
    (:class:`PoseFilter`), thinned to one per 1/update_frequency slot and returned for
    publishing; anything else is counted and dropped. Never raises on data."""

    def __init__(self, bodies: Sequence[str], limits: PoseLimits, frequency: float,
                 use_sender_stamp: bool = True) -> None:
        if not (math.isfinite(frequency) and frequency > 0):
            raise ValueError("update_frequency must be positive, got {!r}".format(frequency))
        self.tracks = {b: TrackedBody(limits.for_body(b)) for b in bodies}
        self.mappers = {b: StampMapper() for b in bodies}
        self.frequency = frequency
        self.use_sender_stamp = use_sender_stamp
        self.unknown = set()  # type: set
        self.unknown_count = 0
        self._slot = {}  # type: dict

    def pose(self, pose, now: float) -> Optional[Sample]:
        """The sample to publish (its stamp is the message's) for a protocol Pose received
        at ``now``, or None."""
        track = self.tracks.get(pose.name)
        if track is None:
            self.unknown_count += 1
            if len(self.unknown) < 64:
                self.unknown.add(pose.name)
            return None
        stamp = pose.stamp if self.use_sender_stamp else self.mappers[pose.name].local(
            pose.stamp, now)
        sample = track.update(stamp, pose.x, pose.y, pose.z, pose.qx, pose.qy, pose.qz, pose.qw)
        if sample is None:
            return None
        slot = math.floor(sample.stamp * self.frequency)
        if slot == self._slot.get(pose.name):
            return None  # one pose per 1/update_frequency slot
        self._slot[pose.name] = slot
        return sample
