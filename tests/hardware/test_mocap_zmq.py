"""Motion capture over ZeroMQ (`--mocap zmq:`): frames by body name, capture times mapped from
the publisher's wall clock onto the backend's, malformed messages counted and skipped."""

import time

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from swarmhive.hardware.mocap_zmq import ZmqPoseSource  # noqa: E402
from swarmhive.mission.mocap_stream import encode_frame  # noqa: E402


def test_frames_arrive_by_name_with_their_capture_time_on_the_backend_clock():
    context = zmq.Context()
    publisher = context.socket(zmq.PUB)
    publisher.bind("tcp://127.0.0.1:*")
    address = publisher.getsockopt(zmq.LAST_ENDPOINT).decode()
    backend_t0 = time.monotonic() - 100.0  # the backend's clock reads 100 s now
    source = ZmqPoseSource(address, ["cf2", "cf1"], clock=lambda: time.monotonic() - backend_t0,
                           context=context)
    try:
        positions = np.array([[1.0, 2.0, 0.5], [3.0, 4.0, 1.0]])
        quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
        frames = []
        deadline = time.monotonic() + 5.0
        while not frames and time.monotonic() < deadline:  # a SUB joins a moment after connect
            publisher.send(b"not json")
            publisher.send(encode_frame(time.time() - 0.05, ["cf1", "cf2"], positions,
                                        quaternions, np.array([True, False])))
            time.sleep(0.02)
            frames = source.poll()
        assert frames, "no frame arrived"
        frame = frames[-1]
        now = time.monotonic() - backend_t0
        assert frame.t_capture == pytest.approx(now - 0.05, abs=0.03)  # 50 ms old, mapped
        assert list(frame.valid) == [False, True]  # cf2 unseen; cf1 is the second body asked
        np.testing.assert_allclose(frame.positions[1], positions[0])
        assert source.bad_messages >= 1 and source.frames_received >= 1
    finally:
        source.close()
        publisher.close()
        context.term()
