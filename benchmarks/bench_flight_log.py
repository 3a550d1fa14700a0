"""Time per call of each FlightLog method, beside a reference measured in the same run; then
one short flight flown and replayed in this process, and what the replay topics add to its log.

    .venv/bin/python benchmarks/bench_flight_log.py

The reference is json.dumps of a three-drone setpoint dict (the work any JSON logger does), so
the figures can be compared across machines whose absolute speed drifts. The replay's reference
is the time to fly the same flight (`fly_sim`: simulation, vision, log, figure).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from swarmhive.config import load_scenario
from swarmhive.experiments.fly import fly_sim
from swarmhive.logs import FlightLog
from swarmhive.logs.flight_log import CONFIG_TOPIC, OBSERVATIONS_TOPIC, SETPOINTS_TOPIC
from swarmhive.logs.log_reader import read_flight_log
from swarmhive.logs.replay import replay_flight
from swarmhive.mission.interface import MocapFrame, Observations, TagDetection

CALLS = 2000
DRONES = ["leader", "follower_2L", "follower_3R"]
REPLAY_TOPICS = {CONFIG_TOPIC, OBSERVATIONS_TOPIC}


def per_call_us(fn, calls: int = CALLS) -> float:
    start = time.perf_counter()
    for k in range(calls):
        fn(k)
    return (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    rng = np.random.default_rng(0)
    positions = rng.normal(size=(3, 3))
    quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    frame = rng.integers(0, 255, (480, 640), dtype=np.uint8)
    frame[::2] = 128  # half texture: closer to a rendered frame than pure noise
    payload = {"t": 0.0, "drones": [{"name": n, "mode": 1, "position": [0.1, 0.2, 0.3],
                                     "velocity": [0.0, 0.0, 0.0]} for n in DRONES]}
    reference = per_call_us(lambda k: json.dumps(payload))
    print(f"reference json.dumps(3-drone setpoints): {reference:8.1f} us")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        with FlightLog(path, DRONES, camera_every_n=1) as log:
            cases = {
                "log_drone_poses": lambda k: log.log_drone_poses(k * 0.02, positions,
                                                                 quaternions),
                "log_platform_pose": lambda k: log.log_platform_pose(k * 0.02, positions[0],
                                                                     0.3),
                "log_setpoints": lambda k: log.log_setpoints(k * 0.02, np.ones(3, int),
                                                             positions, positions, positions,
                                                             positions[0]),
                "log_goals": lambda k: log.log_goals(k * 0.02, positions),
                "log_estimate": lambda k: log.log_estimate(k * 0.02, positions[0],
                                                           positions[1], 0.1),
                "log_detection": lambda k: log.log_detection(k * 0.02, k * 0.02 - 0.045, 0,
                                                             positions[0], np.eye(3), False,
                                                             positions[1], 0.1),
                "log_observations": lambda k: log.log_observations(_observations(k * 0.02)),
                "log_phase": lambda k: log.log_phase(k * 0.02, "track", "tag seen"),
            }
            tick = 0.0
            for name, fn in cases.items():
                us = per_call_us(fn)
                tick += us if name != "log_phase" else 0.0
                print(f"{name:>20}: {us:8.1f} us  ({us / reference:5.1f} x reference)")
            jpeg = per_call_us(lambda k: log.log_camera_frame(k / 30, frame), calls=200)
            print(f"{'log_camera_frame':>20}: {jpeg:8.1f} us  ({jpeg / reference:5.1f} x "
                  "reference), per kept 640x480 frame")
        size_mb = path.stat().st_size / 1e6
    print(f"one 50 Hz tick (all but phase and camera): {tick:.0f} us; "
          f"camera at 10 fps adds {jpeg * 10 / 50:.0f} us per tick on average")
    print(f"file size: {size_mb:.1f} MB")
    flight_and_replay()


def _observations(t: float) -> Observations:
    """A typical 50 Hz tick: two 100 Hz mocap frames of three drones, one tag detection."""
    rng = np.random.default_rng(1)
    frames = [MocapFrame(t - dt, rng.normal(size=(3, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)),
                         np.ones(3, bool)) for dt in (0.015, 0.005)]
    detection = TagDetection(t - 0.05, t - 0.001, 0, rng.normal(size=3), np.eye(3),
                             rng.uniform(0, 640, (4, 2)), decision_margin=50.0)
    return Observations(t, frames, [detection], np.ones(3, bool))


def flight_and_replay() -> None:
    """Fly the paper scenario (static pad, seed 3), then read and replay its log."""
    scenario = load_scenario(None).with_overrides(**{"robot.path.speed_mps": 0.0})
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        start = time.perf_counter()
        record = fly_sim(scenario, "paper", 3, out, quiet=True)
        fly_s = time.perf_counter() - start
        log = out / "flight.mcap"
        start = time.perf_counter()
        flight = read_flight_log(log)
        read_s = time.perf_counter() - start
        start = time.perf_counter()
        result = replay_flight(flight)
        replay_s = time.perf_counter() - start
        print(f"fly one trial ({record['sim_time_s']:.1f} s simulated, {result.ticks} ticks): "
              f"{fly_s:6.2f} s  (reference)")
        print(f"  replay it: read and check {read_s:5.2f} s + ground station {replay_s:5.2f} s"
              f" = {(read_s + replay_s) / fly_s:5.1%} of the flight; identical: "
              f"{result.identical}, max position difference {result.max_position_diff_m:g} m")
        _size_growth(log, out)


def _size_growth(log: Path, out: Path) -> None:
    """Bytes the replay data adds: the log rewritten by one writer with and without it."""
    raw: dict[str, int] = {}
    with log.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            raw[channel.topic] = raw.get(channel.topic, 0) + len(message.data)
    full, stripped = out / "full.mcap", out / "stripped.mcap"
    _rewrite(log, full, strip=False)
    _rewrite(log, stripped, strip=True)
    grown = full.stat().st_size - stripped.stat().st_size
    print(f"  log as written: {log.stat().st_size / 1e6:.2f} MB; rewritten with zstd: "
          f"{full.stat().st_size / 1e6:.2f} MB, without the replay data "
          f"{stripped.stat().st_size / 1e6:.2f} MB: +{grown / 1e3:.0f} kB "
          f"(+{grown / stripped.stat().st_size:.1%})")
    print(f"  uncompressed: {OBSERVATIONS_TOPIC} {raw[OBSERVATIONS_TOPIC] / 1e3:.0f} kB, "
          f"{CONFIG_TOPIC} {raw[CONFIG_TOPIC] / 1e3:.1f} kB, {SETPOINTS_TOPIC} "
          f"{raw[SETPOINTS_TOPIC] / 1e3:.0f} kB (with acceleration and yaw), camera "
          f"{raw['/camera/image'] / 1e3:.0f} kB")


def _rewrite(source: Path, target: Path, strip: bool) -> None:
    """Copy a log; with `strip`, as it was before replay support (no replay topics, setpoints
    without acceleration and yaw)."""
    with source.open("rb") as stream, target.open("wb") as sink:
        writer = Writer(sink, compression=CompressionType.ZSTD)
        writer.start()
        channels: dict[int, int] = {}
        for schema, channel, message in make_reader(stream).iter_messages():
            data = message.data
            if strip and channel.topic in REPLAY_TOPICS:
                continue
            if strip and channel.topic == SETPOINTS_TOPIC:
                document = json.loads(data)
                for drone in document["drones"]:
                    drone.pop("acceleration"), drone.pop("yaw")
                data = json.dumps(document).encode()
            if channel.id not in channels:
                schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_id)
            writer.add_message(channels[channel.id], message.log_time, data,
                               message.publish_time, message.sequence)
        writer.finish()


if __name__ == "__main__":
    main()
