"""The MCAP flight log reads back with the expected topics, schemas, counts and sim log times."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from swarmhive.geometry import quat_from_yaw
from swarmhive.logs import FlightLog

DRONES = ["leader", "follower_2L", "follower_3R"]
TICK_S = 0.02  # 50 Hz ground station
TICKS = 50
CAMERA_FRAMES = 30  # 30 fps for 1 s
T0 = 12.5  # s: a flight that does not start at zero, to tell sim time from file offsets
WALL_NS = 1_750_000_000_123_456_789  # the wall clock at the flight's start (June 2025)


def log_time_ns(t: float) -> int:
    """Where backend time t lands on the log's timeline: anchored at the flight's start."""
    return WALL_NS + round(t * 1e9) - round(T0 * 1e9)


def write_synthetic_flight(path: Path, camera_every_n: int = 3) -> None:
    """One second of a three-drone flight over a platform driving +x at 1 m/s."""
    rng = np.random.default_rng(3)
    with FlightLog(path, DRONES, camera_every_n=camera_every_n,
                   metadata={"scenario": "paper", "seed": "3"}, wall_start_ns=WALL_NS,
                   backend_start_s=T0) as log:
        log.log_phase(T0, "takeoff", "armed")
        for k in range(TICKS):
            t = T0 + k * TICK_S
            platform = np.array([t - T0, 0.0, 0.7])
            positions = platform + np.array([[-1.0, 0.0, 0.5], [-1.2, 0.3, 0.5],
                                             [-1.2, -0.3, 0.5]])
            log.log_drone_poses(t, positions, quat_from_yaw(np.zeros(3)))
            log.log_platform_pose(t, platform, 0.0)
            log.log_setpoints(t, np.ones(3, int), positions, np.tile([1.0, 0.0, 0.0], (3, 1)))
            log.log_goals(t, positions + [0.1, 0.0, 0.0])
            log.log_estimate(t, platform, np.array([1.0, 0.0, 0.0]), 0.0)
        for k in range(CAMERA_FRAMES):
            t = T0 + k / 30.0
            log.log_camera_frame(t, rng.integers(0, 255, (480, 640), dtype=np.uint8))
        for k in range(10):  # detections captured at 10 Hz, arriving 45 ms later
            t_capture = T0 + 0.1 * k
            log.log_detection(t_capture + 0.045, t_capture, 0, np.array([0.0, 0.1, 1.5]),
                              np.eye(3), k % 4 == 3, np.array([t_capture - T0, 0.0, 0.7]), 0.0)
        log.log_phase(T0 + 0.5, "search", "reached take-off height")


def read_back(path: Path):
    with path.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        messages = [(channel.topic, message, schema)
                    for schema, channel, message in reader.iter_messages()]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    topics = {c.topic: c for c in summary.channels.values()}
    counts = {summary.channels[cid].topic: n
              for cid, n in summary.statistics.channel_message_counts.items()}
    schemas = {topic: summary.schemas[c.schema_id] for topic, c in topics.items()}
    return topics, counts, schemas, messages, metadata


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "flight.mcap"
    write_synthetic_flight(path)
    return read_back(path)


def test_flight_log_has_expected_topics_and_schemas(flight) -> None:
    topics, _, schemas, _, metadata = flight
    expected = {
        "/tf": ("foxglove.FrameTransforms", "protobuf"),
        "/platform/truth": ("foxglove.PoseInFrame", "protobuf"),
        "/vision/detections": ("swarmhive.TagDetection", "json"),
        "/setpoints": ("swarmhive.Setpoints", "json"),
        "/apf/goals": ("foxglove.SceneUpdate", "protobuf"),
        "/mission/phase": ("swarmhive.PhaseChange", "json"),
        "/log": ("foxglove.Log", "protobuf"),
        "/camera/image": ("foxglove.CompressedImage", "protobuf"),
        "/estimate": ("swarmhive.PlatformEstimate", "json"),
    }
    assert set(topics) == set(expected)
    for topic, (schema_name, encoding) in expected.items():
        assert schemas[topic].name == schema_name, topic
        assert topics[topic].message_encoding == encoding, topic
    assert json.loads(schemas["/vision/detections"].data)["properties"]["latency_s"]
    assert metadata["swarmhive"] == {"scenario": "paper", "seed": "3"}
    assert metadata["swarmhive.clock"] == {"wall_start_ns": str(WALL_NS),
                                           "backend_start_s": repr(T0)}


def test_flight_log_message_counts(flight) -> None:
    _, counts, _, _, _ = flight
    # /tf: drones, platform truth and estimate each tick.
    assert counts["/tf"] == 3 * TICKS
    assert counts["/platform/truth"] == TICKS
    assert counts["/setpoints"] == counts["/apf/goals"] == counts["/estimate"] == TICKS
    assert counts["/vision/detections"] == 10
    assert counts["/mission/phase"] == counts["/log"] == 2
    assert counts["/camera/image"] == CAMERA_FRAMES // 3  # every third frame kept


def test_flight_log_times_start_at_the_wall_clock_and_keep_sim_time(flight) -> None:
    _, _, _, messages, _ = flight
    setpoints = [(m.log_time, json.loads(m.data)) for topic, m, _ in messages
                 if topic == "/setpoints"]
    expected_ns = [log_time_ns(T0 + k * TICK_S) for k in range(TICKS)]
    assert sorted(log_time for log_time, _ in setpoints) == expected_ns
    assert min(log_time for log_time, _ in setpoints) == WALL_NS  # the flight's first tick
    for log_time, body in setpoints:  # the message keeps the backend's own time
        assert log_time == log_time_ns(body["t"])
    detections = [(m.log_time, json.loads(m.data)) for topic, m, _ in messages
                  if topic == "/vision/detections"]
    for log_time, body in detections:
        assert log_time == log_time_ns(body["t_arrival"])  # logged when it arrived
        assert body["latency_s"] == pytest.approx(0.045, abs=1e-9)
    assert sum(body["predicted"] for _, body in detections) == 2
    camera_times = sorted(m.log_time for topic, m, _ in messages if topic == "/camera/image")
    assert camera_times[1] - camera_times[0] == pytest.approx(0.1e9, abs=1)  # 30 fps / 3


def test_setpoints_name_every_drone_in_order(flight) -> None:
    _, _, _, messages, _ = flight
    first = next(json.loads(m.data) for topic, m, _ in messages if topic == "/setpoints")
    assert [d["name"] for d in first["drones"]] == DRONES
    assert first["drones"][0]["position"] == pytest.approx([-1.0, 0.0, 1.2])
    assert first["t"] == pytest.approx(T0)


def test_drone_transforms_name_every_drone_frame(flight) -> None:
    # No protobuf runtime here to decode with; protobuf stores strings verbatim, so the child
    # frame ids must appear in each /tf message of drone poses, in the drones' order.
    _, _, _, messages, _ = flight
    first = next(m for topic, m, _ in messages if topic == "/tf")
    offsets = [first.data.find(name.encode()) for name in DRONES]
    assert all(o >= 0 for o in offsets) and offsets == sorted(offsets)
    assert b"world" in first.data


def test_two_logs_at_once_do_not_share_channels(tmp_path: Path) -> None:
    with FlightLog(tmp_path / "a.mcap", ["a"]) as a, FlightLog(tmp_path / "b.mcap", ["b"]) as b:
        a.log_phase(1.0, "takeoff", "a")
        b.log_phase(2.0, "takeoff", "b")
        b.log_phase(3.0, "search", "b")
    assert read_back(tmp_path / "a.mcap")[1]["/mission/phase"] == 1
    assert read_back(tmp_path / "b.mcap")[1]["/mission/phase"] == 2
