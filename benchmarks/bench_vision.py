"""Per-frame times of the leader's vision pipeline on one core (median over frames).

Run: .venv/bin/python benchmarks/bench_vision.py [--frames N]

Printed beside the reference measured in the same run: full-frame AprilTag 3 at quad_decimate
1 (the reference figures measured ~22 ms for it and ~4.5 ms at decimate 2 on this kind of
machine). Targets: render <= 1 ms, full frame <= 6 ms, tracking mode (ROI detection + pose +
flow) <= 2 ms. The scene: the paper scenario, the leader approaching the tag from 3 m to 1 m
at 10 degrees off its axis, with motion blur from 0.5 m/s and a 0.3 rad/s yaw rate.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from swarmhive.config import load_scenario
from swarmhive.sim.render import FrameRenderer, LeaderState, leader_pose_viewing_tag
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import LeaderTracker, TagDetector
from swarmhive.vision.flow import rigid_transform, select_features, track_features

PAD = np.array([0.0, 0.0, 0.70])
ZERO3 = np.zeros(3)


def _median_ms(function, items) -> float:
    times = []
    for item in items:
        start = time.perf_counter()
        function(item)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=90)
    args = parser.parse_args()
    cv2.setNumThreads(1)  # one core, as the targets say
    scenario = load_scenario()
    renderer = FrameRenderer(scenario)
    camera = renderer.camera
    rng = np.random.default_rng(0)
    ranges = np.linspace(3.0, 1.0, args.frames)
    poses = [leader_pose_viewing_tag(renderer, PAD, 0.0, r, np.radians(10.0)) for r in ranges]
    velocity, rates = np.array([0.5, 0.0, 0.0]), np.array([0.0, 0.0, 0.3])

    def render(pose):
        return renderer.render(LeaderState(pose[0], pose[1], velocity, rates),
                               PlatformState(np.asarray(PAD, float), 0.0, ZERO3, 0.0), rng)

    render_ms = _median_ms(render, poses)
    frames = [render(pose) for pose in poses]
    full2 = TagDetector(camera, quad_decimate=2.0, threads=1)
    full1 = TagDetector(camera, quad_decimate=1.0, threads=1)
    full2_ms = _median_ms(full2.detect, frames)
    full1_ms = _median_ms(full1.detect, frames)
    detections = [full2.detect(frame)[0] for frame in frames]

    def roi_of(det):
        size = float(np.ptp(det.corners_px, axis=0).max())
        margin = scenario.vision.roi_margin_px + 0.2 * size
        low, high = det.corners_px.min(axis=0) - margin, det.corners_px.max(axis=0) + margin
        return (*low.astype(int), *high.astype(int))

    roi_ms = _median_ms(lambda i: full2.detect(frames[i], roi_of(detections[i])),
                        range(len(frames)))

    def box_of(det):
        low, high = det.corners_px.min(axis=0) - 4, det.corners_px.max(axis=0) + 4
        return (*low.astype(int), *high.astype(int))

    points = [select_features(frames[i], box_of(detections[i])) for i in range(len(frames))]

    def flow(i):
        found, ok = track_features(frames[i], frames[i + 1], points[i])
        rigid_transform(points[i][ok], found[ok])

    flow_ms = _median_ms(flow, range(len(frames) - 1))
    tracker = LeaderTracker(camera, full2, scenario.vision)
    tracking_times = []
    for i, frame in enumerate(frames):
        start = time.perf_counter()
        result = tracker.process(frame, i / camera.fps)
        if i > 0 and result is not None and result.mode == "roi":
            tracking_times.append(time.perf_counter() - start)
    tracking_ms = 1e3 * float(np.median(tracking_times))
    points_mean = np.mean([len(p) for p in points])

    print(f"vision pipeline, {camera.width}x{camera.height}, one core, median of "
          f"{args.frames} frames (tag at 3 m to 1 m)")
    print(f"  reference: full-frame detection, quad_decimate 1 : {full1_ms:7.2f} ms")
    rows = [("render (FrameRenderer.render)", render_ms, 1.0),
            ("full-frame detection, quad_decimate 2", full2_ms, 6.0),
            ("ROI detection + pose", roi_ms, None),
            (f"flow: LK on {points_mean:.0f} points + RANSAC", flow_ms, None),
            ("tracking mode total (LeaderTracker, ROI frames)", tracking_ms, 2.0)]
    for name, value, target in rows:
        goal = f"target <= {target:g} ms" if target else ""
        ratio = value / full1_ms
        print(f"  {name:48s}: {value:7.2f} ms  ({ratio:5.1%} of decimate 1)  {goal}")
    print(f"  tracker frames in ROI mode: {len(tracking_times)} of {len(frames) - 1}")


if __name__ == "__main__":
    main()
