"""Motion capture as a ZeroMQ stream: the message both ends agree on.

A lab's motion-capture bridge (or the software-in-the-loop world) publishes one message per
frame on a ZeroMQ PUB socket; the ground station's `hardware.mocap_zmq.ZmqPoseSource`
subscribes. One JSON object per frame, rigid bodies by name as motion-capture systems name
them:

    {"v": 1, "t": float, "bodies": {"cf1": [x, y, z, qx, qy, qz, qw] | null, ...}}

`t` is the publisher's wall clock (time.time(), s) at capture, the convention the leader's
camera node uses too (machines kept in sync with chrony/NTP); a body that was not seen in the
frame is null or absent.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

MESSAGE_VERSION = 1


class MocapMessageError(ValueError):
    """A message that is not a version-1 motion-capture frame (one line)."""


@dataclass(frozen=True)
class NamedPoses:
    """One decoded frame: capture time (publisher's wall clock, s) and the poses of the
    requested bodies, in their order (rows of bodies not seen are NaN, `valid` False)."""

    t_wall: float
    positions: np.ndarray  # (N, 3) m
    quaternions: np.ndarray  # (N, 4) x, y, z, w
    valid: np.ndarray  # (N,) bool


def encode_frame(t_wall: float, names: list[str], positions: np.ndarray,
                 quaternions: np.ndarray, valid: np.ndarray) -> bytes:
    bodies: dict[str, list[float] | None] = {}
    for i, name in enumerate(names):
        bodies[name] = ([*map(float, positions[i]), *map(float, quaternions[i])]
                        if valid[i] else None)
    return json.dumps({"v": MESSAGE_VERSION, "t": float(t_wall), "bodies": bodies}).encode()


def decode_frame(raw: bytes, names: list[str]) -> NamedPoses:
    """The poses of `names` in `raw`; MocapMessageError for anything malformed."""
    try:
        message = json.loads(raw)
        if message.get("v") != MESSAGE_VERSION:
            raise MocapMessageError(f"version {message.get('v')!r}, expected {MESSAGE_VERSION}")
        t_wall = float(message["t"])
        bodies = message["bodies"]
        if not math.isfinite(t_wall) or not isinstance(bodies, dict):
            raise MocapMessageError("t must be finite and bodies an object")
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise MocapMessageError(f"not a motion-capture frame: {err}") from None
    n = len(names)
    positions, quaternions = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    valid = np.zeros(n, dtype=bool)
    for i, name in enumerate(names):
        pose = bodies.get(name)
        if pose is None:
            continue
        try:
            values = np.asarray(pose, dtype=float)
        except (ValueError, TypeError):
            raise MocapMessageError(f"body {name!r}: not 7 numbers") from None
        if values.shape != (7,):
            raise MocapMessageError(f"body {name!r}: {values.size} numbers, expected 7")
        if np.all(np.isfinite(values)) and np.linalg.norm(values[3:]) > 0.5:
            positions[i], quaternions[i] = values[:3], values[3:] / np.linalg.norm(values[3:])
            valid[i] = True
    return NamedPoses(t_wall, positions, quaternions, valid)
