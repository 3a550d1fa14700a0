"""A short history of motion-capture frames, to look up the leader's pose at a frame's capture time.

A tag detection reaches the ground station tens of milliseconds after its frame was exposed;
converting it to a platform pose with the leader's pose *now* would add the leader's motion
during that latency to the platform estimate. The history answers "where was drone i at t".
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from swarmhive.mission.interface import MocapFrame


class MocapHistory:
    """The last `horizon_s` seconds of frames, plus the latest valid pose of every drone."""

    def __init__(self, n_drones: int, horizon_s: float = 1.0):
        self.horizon_s = horizon_s
        self._frames: deque[MocapFrame] = deque()
        self.positions = np.full((n_drones, 3), np.nan)
        self.quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (n_drones, 1))
        self.last_seen = np.full(n_drones, -np.inf)  # capture time of each drone's latest pose
        self._ready = False  # every drone's capture time finite (kept up to date by add)

    def add(self, frame: MocapFrame) -> None:
        self._frames.append(frame)
        valid = frame.valid
        if all(valid.tolist()):  # the usual frame: whole copies, cheaper than masked ones
            self.positions[...] = frame.positions
            self.quaternions[...] = frame.quaternions
            self.last_seen[...] = frame.t_capture
        else:
            self.positions[valid] = frame.positions[valid]
            self.quaternions[valid] = frame.quaternions[valid]
            self.last_seen[valid] = frame.t_capture
        # Ready stays ready until a frame brings a capture time that is not finite.
        if not self._ready or not math.isfinite(frame.t_capture):
            self._ready = bool(np.isfinite(self.last_seen).all())
        while self._frames and self._frames[0].t_capture < frame.t_capture - self.horizon_s:
            self._frames.popleft()

    @property
    def ready(self) -> bool:
        return self._ready

    def pose_at(self, index: int, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Drone `index`'s position (linear interpolation) and attitude (nearest frame) at t.

        None when no valid frame of that drone brackets or is within 50 ms of t.
        """
        found = self._position_at(index, t)
        if found is None:
            return None
        position, frame = found
        return np.array(position), frame.quaternions[index].copy()

    def position_at(self, index: int, t: float) -> list[float] | None:
        """pose_at's position as three floats (x, y, z), without the attitude."""
        found = self._position_at(index, t)
        return None if found is None else found[0]

    def _position_at(self, index: int, t: float) -> tuple[list[float], MocapFrame] | None:
        """pose_at's position, on floats (the same products and sums as on its rows), and the
        frame whose attitude it takes."""
        before: MocapFrame | None = None
        after: MocapFrame | None = None
        for frame in reversed(self._frames):
            if not frame.valid[index]:
                continue
            if frame.t_capture <= t:
                before = frame
                break
            after = frame
        if before is None or after is None:
            nearest = before if before is not None else after
            if nearest is None or abs(nearest.t_capture - t) > 0.05:
                return None
            return nearest.positions[index].tolist(), nearest
        span = after.t_capture - before.t_capture
        w = 0.0 if span <= 0 else (t - before.t_capture) / span
        keep = 1 - w
        position = [keep * b + w * a for b, a in zip(before.positions[index].tolist(),
                                                     after.positions[index].tolist(),
                                                     strict=True)]
        return position, (before if w < 0.5 else after)
