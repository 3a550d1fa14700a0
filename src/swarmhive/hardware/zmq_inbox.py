"""Messages waiting on a ZeroMQ SUB socket, each with its arrival on the backend's clock.

The leader's camera node and a motion-capture bridge both stamp what they publish with their
own clock (a motion-capture bridge: time.time(), kept in sync with chrony/NTP; the camera node:
its own, measured by hardware.clock_sync). `drain` gives each waiting message with its arrival
time on the backend's clock and `to_backend`, which maps a wall-clock time of the ground
station onto that clock (never later than the arrival itself).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any


def drain(socket, zmq, clock: Callable[[], float], wall_clock: Callable[[], float],
          multipart: bool = False) -> Iterator[tuple[Any, float, Callable[[float], float]]]:
    """(raw message, t_arrival, to_backend) for every message waiting on `socket`, without
    blocking; with `multipart` the message is the list of its parts. Both clocks are read per
    message, side by side: a drain can be preempted between two messages."""
    while True:
        try:
            raw = socket.recv_multipart(zmq.NOBLOCK) if multipart else socket.recv(zmq.NOBLOCK)
        except zmq.Again:
            return
        t_arrival = clock()
        offset = wall_clock() - t_arrival  # wall time minus backend time, now

        def to_backend(t_wall: float, t_arrival: float = t_arrival,
                       offset: float = offset) -> float:
            return min(t_wall - offset, t_arrival)

        yield raw, t_arrival, to_backend
