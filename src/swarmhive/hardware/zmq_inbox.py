"""Messages waiting on a ZeroMQ SUB socket, each with its arrival on the backend's clock.

The leader's camera node and a motion-capture bridge both stamp what they publish with their
own wall clock (time.time(), machines kept in sync with chrony/NTP). `drain` gives each waiting
message with its arrival time on the backend's clock and `to_backend`, which maps a publisher's
wall-clock time onto that clock (never later than the arrival itself).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator


def drain(socket, zmq, clock: Callable[[], float], wall_clock: Callable[[], float]
          ) -> Iterator[tuple[bytes, float, Callable[[float], float]]]:
    """(raw message, t_arrival, to_backend) for every message waiting on `socket`, without
    blocking. Both clocks are read per message, side by side: a drain can be preempted between
    two messages."""
    while True:
        try:
            raw = socket.recv(zmq.NOBLOCK)
        except zmq.Again:
            return
        t_arrival = clock()
        offset = wall_clock() - t_arrival  # wall time minus backend time, now

        def to_backend(t_wall: float, t_arrival: float = t_arrival,
                       offset: float = offset) -> float:
            return min(t_wall - offset, t_arrival)

        yield raw, t_arrival, to_backend
