"""A lab flight's log and live view: `swarmhive fly --backend cflib --live` against the
simulated swarm in its own processes (real cflib over UDP, motion capture and the camera node
over ZeroMQ), watched by a Foxglove WebSocket client while it flies, its flight.mcap read back.

One flight serves every test here: the live client's channels, the log's schemas and frames
(the checks every simulated log passes, tests/logs/test_log_schemas.py), the telemetry against
motion capture, the camera node's images and the camera clock's offset."""

from __future__ import annotations

import asyncio
import json
import threading
from importlib import resources

import cv2
import jsonschema
import numpy as np
import pytest
import yaml

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from swarmhive.cli import main  # noqa: E402
from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.telemetry import HardwareSnapshot, HardwareTelemetry  # noqa: E402
from swarmhive.logs import FlightLog  # noqa: E402
from swarmhive.logs.hardware_topics import HardwareTopics  # noqa: E402
from swarmhive.logs.topics import JSON_SCHEMAS  # noqa: E402
from swarmhive.sitl import SitlProcesses  # noqa: E402
from tests.hardware.conftest import free_base_port, free_tcp_port, time_bound  # noqa: E402
from tests.logs.foxglove_client import SUBPROTOCOLS, watch  # noqa: E402
from tests.logs.mcap_checks import (  # noqa: E402
    assert_frames_reach_the_world,
    assert_schemas_known,
    read_messages,
)

START = np.array([[-2.5, 0.0, 0.0], [-2.5, 0.4, 0.0], [-2.5, -0.4, 0.0]])  # m
VBAT_V = 3.9  # the simulated drones' battery
HARDWARE_TOPICS = {"/hardware/telemetry", "/camera/clock", "/camera/image",
                   "/camera/annotations", "/camera/calibration"}


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """One paper mission flown by the CLI with --live, a client watching; the trial record,
    the log's messages, the live client's channels and counts."""
    folder = tmp_path_factory.mktemp("hardware-log")
    out, port = folder / "flight", free_tcp_port()
    scenario = load_scenario()
    with time_bound(90.0):
        with SitlProcesses(scenario, seed=3, start_positions=START, vbat_v=VBAT_V,
                           base_port=free_base_port(3)) as sitl:
            swarm = folder / "crazyflies.yaml"
            swarm.write_text(yaml.safe_dump(sitl.crazyflies_document(), sort_keys=False))
            argv = ["fly", "--backend", "cflib", "--crazyflies", str(swarm),
                    "--mocap", "zmq:" + sitl.mocap_address, "--camera", sitl.camera_address,
                    "--out", str(out), "--quiet", "--live", "--live-port", str(port)]
            done, result = threading.Event(), {}

            def fly() -> None:
                try:
                    result["code"] = main(argv)
                finally:
                    done.set()

            flying = threading.Thread(target=fly)
            flying.start()
            try:
                live = asyncio.run(watch(port, done))
            finally:
                flying.join()
    assert result["code"] == 0
    record = json.loads((out / "trial.json").read_text())
    return record, read_messages(out / "flight.mcap"), live


def test_the_live_view_serves_the_logs_channels_with_the_hardware_ones(flown) -> None:
    _, messages, (protocol, channels, counts) = flown
    assert protocol in SUBPROTOCOLS
    # The same channels; none the simulator alone fills (/platform/truth) is advertised.
    assert set(channels.values()) == set(messages), "the live view's channels are the log's"
    for topic in HARDWARE_TOPICS | {"/tf", "/scene", "/setpoints", "/mission/phase",
                                    "/ground_station/observations"}:
        assert counts.get(topic, 0) > 0, topic
    assert counts["/hardware/telemetry"] >= 0.8 * len(messages["/hardware/telemetry"])


def test_a_flown_log_has_well_known_or_shipped_schemas_and_frames_to_the_world(flown) -> None:
    _, messages, _ = flown
    assert HARDWARE_TOPICS <= set(messages)
    assert "/platform/truth" not in messages, "a lab does not know where the robot is"
    assert_schemas_known(messages)
    used = assert_frames_reach_the_world(messages)
    names = [d.name for d in load_scenario().drones]
    assert {"world", "leader_camera", "platform_estimate"} <= used
    assert {f"{n}_onboard" for n in names} <= used, "the onboard estimates are in the 3-D view"
    for topic in ("/hardware/telemetry", "/camera/clock"):
        schema = JSON_SCHEMAS[messages[topic][0][1].name]
        for _, _, body in messages[topic][:50]:
            jsonschema.validate(body, schema)


def _mocap_at(messages) -> tuple[np.ndarray, np.ndarray]:
    times, positions = [], []
    for _, _, body in messages["/ground_station/observations"]:
        for frame in body["mocap"]:
            times.append(frame["t_capture"])
            positions.append(frame["positions"])
    return np.array(times), np.array(positions, dtype=float)


def test_telemetry_is_the_drones_own_state_at_their_log_rate(flown) -> None:
    record, messages, _ = flown
    telemetry = [body for _, _, body in messages["/hardware/telemetry"]]
    # 10 Hz, as the drones log, on the loop's ticks (50 Hz; fewer on a starved machine):
    # never more, and one in each tenth of a second that had a tick.
    times = np.array([body["t"] for body in telemetry])
    ticks = np.array([body["t"] for _, _, body in messages["/setpoints"]])
    tenths_ticked = len(set(np.floor((ticks - times[0]) / 0.1).tolist()))
    assert 0.8 * tenths_ticked <= len(times) <= 10 * (times[-1] - times[0]) + 2
    mocap_t, mocap_p = _mocap_at(messages)
    errors = []
    for body in telemetry[10:]:
        onboard = np.array(body["onboard_position"], dtype=float)
        nearest = np.argmin(np.abs(mocap_t - body["t"]))
        errors.append(np.linalg.norm(onboard - mocap_p[nearest], axis=1))
        assert body["battery_v"] == pytest.approx([VBAT_V] * 3, abs=0.05)
        assert all(body["link_ok"]) and body["safety_state"] == "nominal"
    # The estimate fed with motion capture sits on it, behind by the extpos path and the log
    # period (median 4.2 cm at about 1 m/s on an idle machine); another drone's is 0.4 m away.
    assert np.median(errors) < 0.1
    last = telemetry[-1]
    assert all(0 < v < 100 for v in last["latency_ms"]), "cflib's echo ping answered"
    assert last["link_quality_pct"] == [None] * 3, "a UDP link reports no radio statistics"
    assert all(5 < r < 60 for r in last["log_rate_hz"]), last["log_rate_hz"]
    assert last["link_drops"] == record["link_drops"]


def test_the_camera_nodes_images_are_logged_with_their_annotations(flown) -> None:
    _, messages, _ = flown
    images = messages["/camera/image"]
    annotations = messages["/camera/annotations"]
    assert len(images) >= 20
    assert [a[0] for a in annotations] == [i[0] for i in images], "one per image, its time"
    gray = cv2.imdecode(np.frombuffer(images[-1][2]["data"][0], np.uint8),
                        cv2.IMREAD_UNCHANGED)
    assert gray.shape == (480, 640)
    texts = [a[2]["texts"][0]["text"][0] for a in annotations]
    assert sum(" detected " in t for t in texts) >= 5, texts[:5]
    # Capture times on the flight's clock: in order, within the flight (its landing too).
    stamps = [i[0] for i in images]
    assert stamps == sorted(stamps)
    first_tick = messages["/setpoints"][0][0]
    last = max(m[-1][0] for topic, m in messages.items() if topic != "/camera/image")
    assert first_tick <= stamps[0] and stamps[-1] <= last


def test_the_camera_clock_offset_is_measured_and_recorded(flown) -> None:
    record, messages, _ = flown
    estimates = [body for _, _, body in messages["/camera/clock"]]
    assert estimates[-1]["exchanges"] >= 10
    # One machine, one clock: the offset is zero, within its bound (half a round trip on
    # loopback: a millisecond on an idle machine, tens on a loaded one).
    for body in estimates:
        assert abs(body["offset_s"]) <= body["uncertainty_s"] + 1e-4
        assert body["uncertainty_s"] < 0.05
    schema = json.loads(resources.files("swarmhive.schemas").joinpath("trial.schema.json")
                        .read_text())
    jsonschema.validate(record, schema)
    clock = record["camera_clock"]
    assert clock["offset_s"] == estimates[-1]["offset_s"]
    assert clock["uncertainty_s"] == estimates[-1]["uncertainty_s"]


def test_safety_events_go_to_their_topic_and_the_log_panel(tmp_path) -> None:
    names = ["a", "b"]
    nan2 = np.full(2, np.nan)
    telemetry = HardwareTelemetry(
        t=1.0, battery_v=np.array([3.7, np.nan]), onboard_positions=np.full((2, 3), np.nan),
        onboard_quaternions=np.full((2, 4), np.nan), link_ok=np.array([True, False]),
        seconds_since_heard=np.array([0.05, np.nan]), log_rate_hz=nan2,
        link_drops=np.array([0, 1]), link_stats={"latency_ms": nan2}, safety_state="landing")
    with FlightLog(tmp_path / "f.mcap", names) as log:
        HardwareTopics(log).log(HardwareSnapshot(1.0, telemetry,
                                                 [(0.9, "radio link lost to drone 1")]))
    messages = read_messages(tmp_path / "f.mcap")
    assert_schemas_known(messages)
    assert [b for _, _, b in messages["/hardware/safety"]] == [
        {"t": 0.9, "reason": "radio link lost to drone 1"}]
    line = messages["/log"][0][2]
    assert line["name"] == ["safety"] and line["message"] == ["radio link lost to drone 1"]
    body = messages["/hardware/telemetry"][0][2]
    jsonschema.validate(body, JSON_SCHEMAS["swarmhive.Telemetry"])
    assert body["battery_v"] == [3.7, None] and body["link_drops"] == [0, 1]
    assert "/tf" not in messages, "no onboard estimate yet: no frame drawn"
