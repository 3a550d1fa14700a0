"""A real simulated flight's flight.mcap, read back with the mcap reader: every channel has a
Foxglove well-known schema or one shipped in the package, every frame has a path to the world,
and the camera, scene and slot errors agree with the flight's own record."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from swarmhive.config import load_scenario
from swarmhive.experiments.fly import fly_sim
from swarmhive.experiments.metrics import SAFE_LANDING_M
from swarmhive.vision.tags import tag_corners_tag_frame, tag_in_platform
from tests.logs.mcap_checks import (
    assert_frames_reach_the_world,
    assert_schemas_known,
    read_messages,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly")
    scenario = load_scenario(None)
    record = fly_sim(scenario, "paper", 0, out, quiet=True)
    return scenario, record, read_messages(out / "flight.mcap")


def _value(body: dict, name: str, default=0.0):
    return body.get(name, [default])[0]


def _vector(body: dict) -> np.ndarray:
    return np.array([_value(body, axis) for axis in "xyz"])


def _quaternion(body: dict) -> np.ndarray:
    return np.array([_value(body, axis) for axis in "xyzw"])


def _stamp_ns(body: dict) -> int:
    stamp = body["timestamp"][0]
    return int(_value(stamp, "seconds", 0)) * 1_000_000_000 + int(_value(stamp, "nanos", 0))


def _doubles(body: dict, name: str) -> np.ndarray:
    return np.array(struct.unpack(f"<{len(body[name][0]) // 8}d", body[name][0]))


def test_every_channel_has_a_well_known_or_shipped_schema(flight) -> None:
    """(A flown flight's log passes the same checks: tests/hardware/test_hardware_log.py.)"""
    _, _, messages = flight
    assert len(messages) >= 15
    assert_schemas_known(messages)


def test_every_frame_id_has_a_transform_path_to_the_world(flight) -> None:
    _, _, messages = flight
    used = assert_frames_reach_the_world(messages)
    assert {"world", "leader", "leader_camera", "platform", "platform_estimate"} <= used


def test_log_times_are_anchored_at_the_wall_clock_start(flight) -> None:
    _, record, messages = flight
    times = [(log_time, body["t"]) for log_time, _, body in messages["/setpoints"]]
    offsets = [log_time - round(t * 1e9) for log_time, t in times]
    assert max(offsets) - min(offsets) <= 1  # one anchor, the backend's time kept
    assert offsets[0] > 1.7e18  # after 2023: the wall clock, not 1970
    assert times[-1][1] - times[0][1] == pytest.approx(record["sim_time_s"], abs=1.1)


def _pose_at(messages, child: str, t_ns: int) -> tuple[np.ndarray, Rotation]:
    best = None
    for _, _, body in messages["/tf"]:
        for transform in body["transforms"]:
            if transform["child_frame_id"][0] != child:
                continue
            dt = abs(_stamp_ns(transform) - t_ns)
            if best is None or dt < best[0]:
                best = (dt, transform)
    assert best is not None, child
    transform = best[1]
    return (_vector(transform["translation"][0]),
            Rotation.from_quat(_quaternion(transform["rotation"][0])))


def test_tag_annotations_match_the_tag_projected_through_calibration_and_transforms(
        flight) -> None:
    """Annotated corners of decoded tags against the true tag projected with the logged
    calibration and the logged /tf chain world -> leader -> leader_camera: what Foxglove
    draws in the 3-D view must sit where the image shows the tag."""
    scenario, _, messages = flight
    calibration = messages["/camera/calibration"][0][2]
    k = _doubles(calibration, "K").reshape(3, 3)
    images = {_stamp_ns(body) for _, _, body in messages["/camera/image"]}
    corners_tag = tag_corners_tag_frame(scenario.tag.size_m)
    tag_pose = tag_in_platform(scenario.tag)
    errors, decoded = [], 0
    for _, _, body in messages["/camera/annotations"]:
        stamp = _stamp_ns(body)
        assert stamp in images  # one annotation per logged frame, on its timestamp
        text = body["texts"][0]["text"][0]
        if " detected " not in text:
            continue
        decoded += 1
        outline = body["points"][-1]["points"]
        annotated = np.array([[_value(p, "x"), _value(p, "y")] for p in outline])
        leader_p, leader_r = _pose_at(messages, "leader", stamp)
        mount_p, mount_r = _pose_at(messages, "leader_camera", stamp)
        platform_p, platform_r = _pose_at(messages, "platform", stamp)
        world = platform_r.apply(tag_pose.transform(corners_tag)) + platform_p
        in_leader = leader_r.inv().apply(world - leader_p)
        in_camera = mount_r.inv().apply(in_leader - mount_p)
        pixels = (k @ (in_camera / in_camera[:, 2:3]).T).T[:, :2] + 0.5  # Foxglove pixels
        errors.append(np.abs(pixels - annotated).max())
    assert decoded >= 10
    # The leader's pose is logged at the 50 Hz ticks, not at the capture time: it moves
    # between them, so a few pixels; a wrong mount, pitch or pixel origin is tens.
    assert np.median(errors) < 4.0


def test_scene_draws_each_slot_where_the_record_says_with_its_tolerance_ring(flight) -> None:
    scenario, record, messages = flight
    last_scene = messages["/scene"][-1][2]
    pad = next(e for e in last_scene["entities"] if e["id"][0] == "pad")
    circles = []
    for line in pad["lines"]:
        points = np.array([[_value(p, "x"), _value(p, "y")] for p in line["points"]])
        centre = points.mean(axis=0)
        circles.append((centre, np.linalg.norm(points - centre, axis=1).mean()))
    radii = scenario.ground_station.body_radii_m
    for i, drone in enumerate(record["drones"]):
        slot = np.array(drone["slot_xy"])
        found = [r for c, r in circles if np.linalg.norm(c - slot) < 1e-3]
        assert sorted(found) == pytest.approx(sorted([radii[i], SAFE_LANDING_M]), rel=0.01)
    ids = {e["id"][0] for e in last_scene["entities"]}
    assert ids == {"robot", "pad"} | {f"drone/{d.name}" for d in scenario.drones}


def test_last_slot_errors_are_the_landing_errors(flight) -> None:
    _, record, messages = flight
    assert record["outcome"] == "landed"
    last = messages["/mission/slot_error"][-1][2]
    assert last["reference"] == "truth"
    # The record measures at touchdown, the log at the last tick: a drone settles on the
    # moving pad by a centimetre or so in between; a misplaced slot is off by decimetres.
    for drone, error in zip(record["drones"], last["error_m"], strict=True):
        assert error == pytest.approx(drone["landing_error_m"], abs=0.02), drone["name"]


def _layout_topics(value) -> set[str]:
    """Every topic the layout's panels read: topic keys and message paths ("/topic.field")."""
    found: set[str] = set()
    if isinstance(value, dict):
        for key, item in value.items():
            if key.startswith("/"):
                found.add(key)
            found |= _layout_topics(item)
    elif isinstance(value, list):
        for item in value:
            found |= _layout_topics(item)
    elif isinstance(value, str) and value.startswith("/"):
        found.add(value.split(".")[0].split("[")[0])
    return found


def test_shipped_layout_reads_only_topics_the_flight_log_has(flight) -> None:
    from importlib.resources import files

    _, _, messages = flight
    layout = json.loads(files("swarmhive.logs").joinpath("foxglove_layout.json").read_text())
    panels = {panel.split("!")[0] for panel in layout["configById"]}
    assert panels == {"3D", "Image", "Plot", "RosOut"}
    used = _layout_topics(layout["configById"])
    assert {"/camera/image", "/camera/annotations", "/mission/slot_error", "/estimate",
            "/platform/truth", "/log", "/scene"} <= used
    assert used <= set(messages), used - set(messages)
