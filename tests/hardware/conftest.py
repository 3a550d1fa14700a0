"""Fixtures for the hardware path: the simulator served as Crazyflies, flown through cflib."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import time

import numpy as np
import pytest

START = np.array([[-3.0, 0.0, 0.0], [-3.4, 0.4, 0.0], [-3.4, -0.4, 0.0]])  # m, on the floor


_next_base = [20950 + 1000 * (os.getpid() % 8)]


def free_base_port(n: int) -> int:
    """A base port with n consecutive free UDP ports on loopback, never one handed out before in
    this session: a client left over from an earlier test must not reach a later server."""
    for base in range(_next_base[0], _next_base[0] + 10000, 10):
        sockets = []
        try:
            for i in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                sockets.append(s)
                s.bind(("127.0.0.1", base + i))
            _next_base[0] = base + 10
            return base
        except OSError:
            continue
        finally:
            for s in sockets:
                s.close()
    raise RuntimeError("no free UDP ports")


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def time_bound(seconds: float):
    """Fail the code inside with TimeoutError after `seconds` (no pytest-timeout here)."""
    def expired(signum, frame):
        raise TimeoutError(f"test ran past its {seconds:g} s bound")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


class CameraHeartbeats:
    """A camera node's messages with the tag out of view, at 30 Hz on a ZeroMQ PUB socket: the
    stream is alive but carries no detection. `stop()` is the Pi's node dying. `clock_port`:
    the clock server the messages announce (None: none, the clocks taken as synced)."""

    def __init__(self, clock_port: int | None = None):
        import threading

        import zmq

        from swarmhive.hardware.camera_node import encode_result

        self.address = f"tcp://127.0.0.1:{free_tcp_port()}"
        self._publisher = zmq.Context.instance().socket(zmq.PUB)
        self._publisher.bind(self.address)
        self._encode = encode_result
        self._clock_port = clock_port
        self._alive = threading.Event()
        self._alive.set()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        frame = 0
        while self._alive.is_set():
            self._publisher.send(self._encode(frame, time.time(), None, time.time(),
                                              self._clock_port))
            frame += 1
            time.sleep(1 / 30)

    def stop(self) -> None:
        self._alive.clear()

    def close(self) -> None:
        self.stop()
        self._thread.join(timeout=1)
        self._publisher.close()


@pytest.fixture(autouse=True)
def time_limit():
    """Bound every hardware test: fail after 30 s."""
    with time_bound(30.0):
        yield


@pytest.fixture
def sitl():
    """The paper's three drones in the simulator, served on free UDP ports, in real time."""
    from swarmhive.config import load_scenario
    from swarmhive.sim.crtp.sitl import SitlSimulator

    sim = SitlSimulator(load_scenario(), seed=3, start_positions=START,
                        base_port=free_base_port(3))
    with sim:
        yield sim
    assert sim.server.error is None, f"server loop raised {sim.server.error!r}"
