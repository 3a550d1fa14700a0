"""The lab's scorer: the robot's rigid body on a motion-capture stream of its own, landing
errors in the platform frame, the robot's measured speed; and the ground station's inputs,
which never hold the robot's pose, the same whether or not the swarm file declares it."""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml

zmq = pytest.importorskip("zmq")
pytest.importorskip("cflib")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.geometry import quat_from_yaw, rot_z  # noqa: E402
from swarmhive.hardware.cli import connect_lab  # noqa: E402
from swarmhive.hardware.mocap_zmq import ZmqPoseSource  # noqa: E402
from swarmhive.hardware.platform_scoring import PlatformScorer  # noqa: E402
from swarmhive.hardware.swarm_file import PlatformBody  # noqa: E402
from swarmhive.mission.ground_station import GroundStation  # noqa: E402
from swarmhive.mission.interface import MocapFrame, Mode, Observations, SwarmCommand  # noqa: E402
from swarmhive.mission.mocap_stream import encode_frame  # noqa: E402
from tests.hardware.conftest import START  # noqa: E402

NAMES = ["leader", "follower_2L", "follower_3R"]
BODY = PlatformBody("robot", pad_offset_m=(0.12, -0.03, 0.68), yaw_offset_rad=0.4)
# Where the drones rest on the pad (platform frame: pad centre on its surface, x forward)
ON_PAD = np.array([[-0.05, 0.01, 0.0], [-0.06, 0.28, 0.0], [0.02, -0.27, 0.0]])
HEADING, SPEED = 0.7, 0.4  # rad, m/s: the robot drives straight on


class Publisher:
    """A motion-capture bridge on a real ZeroMQ PUB socket."""

    def __init__(self):
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.PUB)
        self.socket.bind("tcp://127.0.0.1:*")
        self.address = self.socket.getsockopt(zmq.LAST_ENDPOINT).decode()

    def send(self, t_wall, names, positions, quaternions, valid=None):
        valid = np.ones(len(names), dtype=bool) if valid is None else valid
        self.socket.send(encode_frame(t_wall, names, positions, quaternions, valid))

    def close(self):
        self.socket.close()
        self.context.term()


def _robot_frames(t: np.ndarray, on_pad: np.ndarray, rng):
    """(frames, 4, 3) positions and (frames, 4, 4) quaternions: the drones riding the pad
    at `on_pad`, then the robot's body, its pad offset and yaw offset applied backwards, with
    1 mm of noise."""
    pad_centre = (np.array([1.0, -2.0, 0.68])
                  + np.outer(t, [SPEED * np.cos(HEADING), SPEED * np.sin(HEADING), 0.0]))
    body_yaw = HEADING - BODY.yaw_offset_rad
    body = pad_centre - rot_z(body_yaw) @ np.asarray(BODY.pad_offset_m)
    drones = pad_centre[:, None, :] + (rot_z(HEADING) @ on_pad.T).T[None]
    positions = np.concatenate([drones, body[:, None, :]], axis=1)
    positions += rng.normal(0.0, 0.001, positions.shape)
    quaternions = np.broadcast_to(quat_from_yaw(body_yaw), (len(t), 4, 4)).copy()
    return positions, quaternions


def _scored(on_pad: np.ndarray, cut: bool = True):
    """Stream 4 s of frames (the robot at SPEED, the drones at `on_pad`) to a scorer and
    return its truth, its measured speed and the drones' radii."""
    publisher = Publisher()
    t0 = time.monotonic()
    clock = lambda: time.monotonic() - t0  # noqa: E731 - the backend's clock
    source = ZmqPoseSource(publisher.address, [*NAMES, BODY.rigid_body], clock=clock)
    scenario = load_scenario()
    gs = GroundStation(scenario.ground_station, "paper")
    scorer = PlatformScorer(source, BODY, 3, scenario.ground_station.pad,
                            scenario.ground_station.mission.on_pad_height_tolerance_m,
                            np.zeros(3), settle_s=0.0)
    rng = np.random.default_rng(5)
    try:
        deadline = time.monotonic() + 5.0
        while not source.poll():  # a SUB joins a moment after connect
            assert time.monotonic() < deadline, "the subscriber never joined"
            publisher.send(time.time(), NAMES, START, np.tile([0, 0, 0, 1.0], (3, 1)))
            time.sleep(0.02)
        scorer.begin()
        start = clock() - 4.5  # the flight began 4.5 s ago: its frames are all in the past
        gs.tick(Observations(start, [MocapFrame(start, START, np.tile([0, 0, 0, 1.0], (3, 1)),
                                                np.ones(3, dtype=bool))]))
        t = np.arange(0.0, 4.0, 0.01)
        positions, quaternions = _robot_frames(t, on_pad, rng)
        wall_start = time.time() - clock() + start  # the frames' times from the mission start
        for k in range(len(t)):
            publisher.send(wall_start + t[k], [*NAMES, "robot"], positions[k], quaternions[k])
        if cut:
            for i in range(3):  # the ground station's touchdown cuts (its log's times)
                gs.cut[i] = True
                gs.log.cut_times[i] = start + 3.0
        command = SwarmCommand.hold(clock(), np.full(3, Mode.IDLE), START, np.zeros(3))
        received = time.monotonic() + 1.0
        while time.monotonic() < received:
            scorer(gs, Observations(clock()), command)
            time.sleep(0.01)
        return scorer.truth(), scorer.measured_speed_mps(), gs.radii
    finally:
        scorer.close()
        publisher.close()


def test_touchdown_points_are_in_the_platform_frame_and_the_robot_speed_is_measured():
    truth, speed, radii = _scored(ON_PAD)
    # the median of 30 frames of 1 mm noise: well under a millimetre off
    np.testing.assert_allclose(truth.touchdown_xy, ON_PAD[:, :2], atol=1.5e-3)
    assert truth.landed_on_pad.all() and not truth.flying.any() and not truth.crashed.any()
    np.testing.assert_allclose(truth.touchdown_time_s, 3.0, atol=1e-6)
    # from the mission's start to the last touchdown (3 s), sampled every 0.5 s
    assert speed == pytest.approx(SPEED, rel=0.02)
    # separations from the scorer's own frames: the closest pair's clearance, less the noise
    i, j = np.triu_indices(3, 1)
    clearance = np.linalg.norm(ON_PAD[i] - ON_PAD[j], axis=1) - radii[i] - radii[j]
    assert truth.min_separation_m == pytest.approx(clearance.min(), abs=0.005)
    assert truth.collisions == 0


def test_a_drone_above_the_pad_or_past_its_rim_has_not_landed():
    elsewhere = ON_PAD.copy()
    elsewhere[1, 2] = 0.35  # hovering over the pad
    elsewhere[2, :2] = [0.0, -0.49]  # past the rim less its edge margin (0.47 m)
    truth, _, _ = _scored(elsewhere, cut=False)
    assert list(truth.landed_on_pad) == [True, False, False]
    # neither is cut, and both are well above their floor: still flying
    assert list(truth.flying) == [False, True, True]
    np.testing.assert_allclose(truth.touchdown_xy[2], [0.0, -0.49], atol=1.5e-3)


def _swarm_file(sitl, folder, platform: bool):
    document = sitl.crazyflies_document()
    if platform:
        document["platform"] = {"rigid_body": "robot", "pad_offset_m": [0.1, 0.0, 0.7]}
    path = folder / ("with.yaml" if platform else "without.yaml")
    path.write_text(yaml.safe_dump(document))
    return path


def _ground_station_inputs(sitl, swarm_file, publisher, frames):
    """The mocap of the Observations the backend hands the ground station while the bridge
    publishes `frames` (drones and robot): (positions, quaternions, valid) per frame."""
    backend, scorer = connect_lab(load_scenario(), swarm_file, f"zmq:{publisher.address}", None)
    names = [*NAMES, "robot"]
    try:
        warm = np.vstack([START, [[9.0, 9.0, 0.7]]])
        deadline = time.monotonic() + 5.0
        while not backend.advance(backend.now() + 0.02).mocap:  # both subscribers joined
            assert time.monotonic() < deadline, "the subscriber never joined"
            publisher.send(time.time(), names, warm, np.tile([0, 0, 0, 1.0], (4, 1)))
        time.sleep(0.2)
        backend.advance(backend.now() + 0.05)
        seen = []
        for positions, quaternions in frames:
            publisher.send(time.time(), names, positions, quaternions)
            time.sleep(0.005)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            seen += backend.advance(backend.now() + 0.02).mocap
        scored = scorer is not None and scorer.poses.poll()
        return [(f.positions, f.quaternions, f.valid) for f in seen], backend.poses, scored
    finally:
        backend.close()
        if scorer is not None:
            scorer.close()


def test_the_ground_stations_inputs_are_the_same_with_or_without_the_platform_body(
        sitl, tmp_path):
    rng = np.random.default_rng(2)
    frames = [(np.vstack([START + rng.normal(0, 0.01, (3, 3)), [[1.0, 2.0, 0.0]]]),
               np.tile(quat_from_yaw(rng.uniform(-3, 3)), (4, 1))) for _ in range(40)]
    publisher = Publisher()
    try:
        without, poses_without, scored_without = _ground_station_inputs(
            sitl, _swarm_file(sitl, tmp_path, False), publisher, frames)
        with_body, poses_with, scored_with = _ground_station_inputs(
            sitl, _swarm_file(sitl, tmp_path, True), publisher, frames)
    finally:
        publisher.close()
    assert poses_with.body_names == poses_without.body_names == NAMES
    assert len(without) == len(with_body) == len(frames)
    for (p0, q0, v0), (p1, q1, v1), (p, q) in zip(without, with_body, frames, strict=True):
        np.testing.assert_allclose(q1, q[:3])
        assert p1.shape == (3, 3) and q1.shape == (3, 4)  # the drones only
        np.testing.assert_array_equal(p0, p1)
        np.testing.assert_array_equal(q0, q1)
        np.testing.assert_array_equal(v0, v1)
        np.testing.assert_allclose(p1, p[:3])
    assert scored_without is False  # no scorer without the body
    assert scored_with and scored_with[-1].positions.shape == (4, 3)  # the scorer's has it
    np.testing.assert_allclose(scored_with[-1].positions[3], [1.0, 2.0, 0.0])
