"""The sensor's datasheet as we simulate it: detection rate and pose error of the leader's
AprilTag pipeline versus range, viewing angle and motion blur, on rendered frames.

`swarmhive vision-sweep --out DIR` writes DIR/sweep.csv, DIR/sweep.md and DIR/sweep.png.
Two slices through the conditions: viewing angle at no blur, and blur facing the tag.
Blur is set in pixels swept during the exposure (a yaw rate of blur / (fx * exposure)).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import Scenario, load_scenario
from swarmhive.sim.render import FrameRenderer, LeaderState, leader_pose_viewing_tag
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import TagDetector

_PAD = np.array([0.0, 0.0, 0.70])
_ZERO3 = np.zeros(3)
_JITTER_M = 0.02
_JITTER_RAD = np.radians(0.5)
RANGES_M = (0.3, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0)
ANGLES_DEG = (0.0, 30.0, 45.0, 60.0, 70.0)
BLURS_PX = (0.0, 4.0, 8.0, 12.0)
COLUMNS = ("range_m", "azimuth_deg", "blur_px", "frames", "detection_rate",
           "position_error_median_m", "position_error_p95_m", "rotation_error_median_deg")


def _condition(renderer, detector, rng, range_m, azimuth_deg, blur_px, frames) -> dict:
    base_position, base_quat = leader_pose_viewing_tag(renderer, _PAD, 0.0, range_m,
                                                       np.radians(azimuth_deg))
    yaw_rate = blur_px / (renderer.camera.fx * renderer.scenario.camera.exposure_s)
    frame_points = np.vstack([np.zeros(3), np.eye(3)])
    position_errors, rotation_errors = [], []
    for _ in range(frames):
        # Jitter the pose by a hover's wobble (2 cm, 0.5 deg) so each condition averages over
        # the tag's sub-pixel phase, which decides detection near the range limit.
        position = base_position + rng.normal(0.0, _JITTER_M, 3)
        quat = (Rotation.from_quat(base_quat)
                * Rotation.from_rotvec(rng.normal(0.0, _JITTER_RAD, 3))).as_quat()
        cam = renderer.tag_corners_cam(position, quat, _PAD, 0.0, frame_points)
        truth_position, truth_rotation = cam[0], (cam[1:] - cam[0]).T
        frame = renderer.render(LeaderState(position, quat, _ZERO3, np.array([0.0, 0.0, yaw_rate])),
                                PlatformState(np.asarray(_PAD, float), 0.0, _ZERO3, 0.0), rng)
        found = detector.detect(frame)
        if found:
            det = found[0]
            position_errors.append(float(np.linalg.norm(det.position_m - truth_position)))
            cos = (np.trace(det.rotation.T @ truth_rotation) - 1.0) / 2.0
            rotation_errors.append(float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    has = bool(position_errors)
    return {"range_m": range_m, "azimuth_deg": azimuth_deg, "blur_px": blur_px,
            "frames": frames, "detection_rate": len(position_errors) / frames,
            "position_error_median_m": float(np.median(position_errors)) if has else None,
            "position_error_p95_m": float(np.percentile(position_errors, 95)) if has else None,
            "rotation_error_median_deg": float(np.median(rotation_errors)) if has else None}


def run_vision_sweep(out_dir: Path, quick: bool = False, seed: int = 0,
                     scenario: Scenario | None = None) -> list[dict]:
    """Run the sweep, write sweep.csv, sweep.md and sweep.png into `out_dir`, return the rows.
    `quick`: 3 frames per condition on a coarser grid (for tests and smoke runs)."""
    scenario = scenario if scenario is not None else load_scenario()
    renderer = FrameRenderer(scenario)
    detector = TagDetector.from_scenario(renderer.camera, scenario)
    rng = np.random.default_rng(seed)
    ranges = RANGES_M[::3] if quick else RANGES_M
    angles = ANGLES_DEG[::2] if quick else ANGLES_DEG
    blurs = BLURS_PX[::2] if quick else BLURS_PX
    frames = 3 if quick else 20
    conditions = [(r, a, 0.0) for a in angles for r in ranges]
    conditions += [(r, 0.0, b) for b in blurs if b > 0 for r in ranges]
    rows = [_condition(renderer, detector, rng, r, a, b, frames) for r, a, b in conditions]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_csv(out_dir / "sweep.csv", rows)
    _write_markdown(out_dir / "sweep.md", rows, scenario)
    _plot(out_dir / "sweep.png", rows, angles, blurs)
    return rows


def _write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def _cm(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.2f}"


def _write_markdown(path: Path, rows: list[dict], scenario: Scenario) -> None:
    lines = [f"# Vision datasheet: tag36h11 {scenario.tag.size_m * 100:.1f} cm, "
             f"{scenario.camera.width_px}x{scenario.camera.height_px}, quad_decimate "
             f"{scenario.vision.quad_decimate:g}, exposure {scenario.camera.exposure_s * 1e3:g} ms",
             "", "| range (m) | angle (deg) | blur (px) | frames | detected | "
             "pos. err. median (cm) | pos. err. p95 (cm) | rot. err. median (deg) |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        rotation = row["rotation_error_median_deg"]
        lines.append(f"| {row['range_m']:.1f} | {row['azimuth_deg']:.0f} | {row['blur_px']:.0f} "
                     f"| {row['frames']} | {100 * row['detection_rate']:.0f} % "
                     f"| {_cm(row['position_error_median_m'])} | {_cm(row['position_error_p95_m'])}"
                     f" | {'-' if rotation is None else f'{rotation:.2f}'} |")
    path.write_text("\n".join(lines) + "\n")


def _plot(path: Path, rows: list[dict], angles, blurs) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for angle in angles:
        sel = [r for r in rows if r["azimuth_deg"] == angle and r["blur_px"] == 0]
        ranges = [r["range_m"] for r in sel]
        axes[0].plot(ranges, [100 * r["detection_rate"] for r in sel], "o-",
                     label=f"{angle:.0f} deg")
        errors = [np.nan if r["position_error_median_m"] is None
                  else 100 * r["position_error_median_m"] for r in sel]
        axes[1].semilogy(ranges, errors, "o-", label=f"{angle:.0f} deg")
    for blur in blurs:
        sel = [r for r in rows if r["azimuth_deg"] == 0 and r["blur_px"] == blur]
        axes[2].plot([r["range_m"] for r in sel], [100 * r["detection_rate"] for r in sel],
                     "o-", label=f"{blur:.0f} px")
    titles = ("detection vs range and viewing angle", "median position error",
              "detection vs range and motion blur (facing)")
    labels = ("detected (%)", "position error (cm)", "detected (%)")
    for axis, title, label in zip(axes, titles, labels, strict=True):
        axis.set_title(title)
        axis.set_xlabel("range (m)")
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
