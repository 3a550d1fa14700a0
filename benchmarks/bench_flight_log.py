"""Time per call of each FlightLog method, beside a reference measured in the same run.

    .venv/bin/python benchmarks/bench_flight_log.py

The reference is json.dumps of a three-drone setpoint dict (the work any JSON logger does), so
the figures can be compared across machines whose absolute speed drifts.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from swarmhive.logs import FlightLog

CALLS = 2000
DRONES = ["leader", "follower_2L", "follower_3R"]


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
                                                             positions, positions),
                "log_goals": lambda k: log.log_goals(k * 0.02, positions),
                "log_estimate": lambda k: log.log_estimate(k * 0.02, positions[0],
                                                           positions[1], 0.1),
                "log_detection": lambda k: log.log_detection(k * 0.02, k * 0.02 - 0.045, 0,
                                                             positions[0], np.eye(3), False,
                                                             positions[1], 0.1),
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


if __name__ == "__main__":
    main()
