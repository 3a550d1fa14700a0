"""The camera node's clock against the ground station's: the two-way exchange's estimate and
its bound, and a node whose clock is seconds off publishing frames whose capture times land
on the ground station's clock within that bound."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.camera_node import CameraNode, DetectionReceiver, clock_address_for  # noqa: E402
from swarmhive.hardware.clock_sync import ClockSample, OffsetFilter  # noqa: E402
from tests.hardware.conftest import free_tcp_port  # noqa: E402


def _exchange(offset_s: float, t1: float, up_s: float, turn_s: float, down_s: float
              ) -> ClockSample:
    """One exchange with the given leg delays, the node's clock `offset_s` ahead."""
    t2 = t1 + up_s + offset_s
    t3 = t2 + turn_s
    return ClockSample(t1, t2, t3, t3 - offset_s + down_s)


@pytest.mark.parametrize("offset_s", [-7.3, 0.0, 2.1])
def test_the_true_offset_lies_within_half_the_round_trip_whatever_the_legs(offset_s):
    rng = np.random.default_rng(4)
    for _ in range(200):
        up, down = rng.exponential(0.02, size=2)  # a Wi-Fi's queues, one leg much slower
        sample = _exchange(offset_s, 100.0, up, rng.uniform(0, 1e-3), down)
        assert sample.round_trip_s == pytest.approx(up + down)
        assert abs(sample.offset_s - offset_s) <= 0.5 * sample.round_trip_s + 1e-12
        assert sample.offset_s - offset_s == pytest.approx(0.5 * (up - down))


def test_the_filter_keeps_the_exchange_that_queued_least():
    window = OffsetFilter(window=4)
    delays = [(0.030, 0.001), (0.002, 0.002), (0.001, 0.040), (0.010, 0.010)]
    for k, (up, down) in enumerate(delays):
        estimate = window.add(_exchange(1.5, 10.0 + k, up, 0.0, down))
    assert estimate is not None and estimate.exchanges == 4
    assert estimate.round_trip_s == pytest.approx(0.004)
    assert estimate.offset_s == pytest.approx(1.5)
    assert estimate.uncertainty_s == pytest.approx(0.002)
    for k in range(4):  # the tight one leaves the window: the next best is chosen
        estimate = window.add(_exchange(1.5, 20.0 + k, 0.02, 0.0, 0.01))
    assert estimate is not None and estimate.round_trip_s == pytest.approx(0.03)
    assert window.add(ClockSample(1.0, 5.0, 5.0, 0.5)) is None  # a clock stepped mid-way


def test_a_clock_step_is_followed_at_the_next_exchange():
    window = OffsetFilter()
    for k in range(8):
        window.add(_exchange(0.2, 10.0 + k, 0.001, 0.0, 0.001))
    # The node's clock steps by half a second; the next exchange is slow, yet it wins.
    estimate = window.add(_exchange(0.7, 20.0, 0.02, 0.0, 0.03))
    assert estimate is not None and estimate.offset_s == pytest.approx(0.695)
    assert window.steps == 1
    estimate = window.add(_exchange(0.7, 21.0, 0.003, 0.0, 0.003))  # a drift-size change: kept
    assert estimate is not None and estimate.offset_s == pytest.approx(0.7)
    assert window.add(_exchange(0.7004, 22.0, 0.003, 0.0, 0.003)).offset_s == pytest.approx(0.7)
    assert window.steps == 1


def test_the_clock_server_sits_beside_the_pub_port():
    assert clock_address_for("tcp://*:5556") == "tcp://*:5557"
    assert clock_address_for("tcp://127.0.0.1:*") == "tcp://127.0.0.1:*"


@pytest.mark.parametrize("node_ahead_s", [-7.3, 2.1])
def test_capture_times_of_an_offset_node_land_on_the_ground_clock(node_ahead_s):
    """The node's clock is `node_ahead_s` off the ground station's; each frame is stamped on
    it, then held 30 ms (a camera's readout and queue) before it is processed. Mapped onto
    the ground station's backend clock, every capture time is where the ground station's own
    clock was at that moment, within the exchange's bound. (Taken as synced clocks, they
    would be seconds off, or clamped to their arrival, 30 ms late.)"""
    scenario = load_scenario()
    address = f"tcp://127.0.0.1:{free_tcp_port()}"
    truth: dict[int, float] = {}  # frame -> the ground's backend clock at its capture

    def node_clock() -> float:
        return time.time() + node_ahead_s

    def frames():
        blank = np.full((scenario.camera.height_px, scenario.camera.width_px), 90, np.uint8)
        for k in range(16):
            t_node, truth[k] = node_clock(), time.monotonic()
            time.sleep(0.03)
            yield t_node, blank
            time.sleep(0.07)

    receiver = DetectionReceiver(address, clock=time.monotonic, wall_clock=time.time)
    node = CameraNode.from_scenario(scenario, frames(), address, frame_every=1)
    node.clock = node_clock
    node.clock_server.clock = node_clock
    time.sleep(0.3)  # the SUB connects before the first frame (ZeroMQ's slow joiner)
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    received, bounds = [], []
    deadline = time.monotonic() + 8.0
    while thread.is_alive() and time.monotonic() < deadline:
        receiver.poll()
        if receiver.clock_offset is not None:
            bounds.append(receiver.clock_offset.uncertainty_s)
        received += receiver.take_frames()
        time.sleep(0.005)
    thread.join(timeout=2.0)
    receiver.poll()
    received += receiver.take_frames()
    offset = receiver.clock_offset
    node.close()
    receiver.close()

    assert offset is not None and offset.exchanges >= 3
    assert abs(offset.offset_s - node_ahead_s) <= offset.uncertainty_s + 1e-4
    assert offset.uncertainty_s < 0.005, "loopback: a round trip of a few ms at most"
    assert sorted(f.frame for f in received) == list(range(16)), \
        "every frame, those sent before the first exchange completed too"
    bound = max(bounds) + 1e-3  # + reading the wall and the monotonic clock side by side
    for frame in received:
        assert abs(frame.t_capture - truth[frame.frame]) <= bound, frame.frame
