"""`swarmhive camera calibrate`: the leader camera's intrinsics from ChArUco board views.

Views come from a folder of images (one board view each) or a live camera (an OpenCV device
index, or a recorded video file), are fitted by `vision.calibration`, and the fit is written
as a camera file (YAML, `config.CameraCalibration`) that a scenario's `camera.calibration` and
`swarmhive camera-node --calibration` take. Bad input raises `CalibrationError` (one line) before
anything is written.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from swarmhive.atomic_files import write_text_atomic
from swarmhive.config import BoardSpec, CameraCalibration
from swarmhive.hardware.camera_node import CameraError, opencv_frames
from swarmhive.vision.calibration import (
    COVERAGE_GRID,
    BoardFinder,
    BoardView,
    CalibrationError,
    CalibrationResult,
    board_image,
    calibrate,
)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")
MM_PER_INCH = 25.4
# Frames of a live camera this close together show nearly the same view: one is kept.
LIVE_VIEW_INTERVAL_S = 0.5


@dataclass(frozen=True)
class Seen:
    """One image or frame looked at: its name and the board view found in it, if any."""

    name: str
    view: BoardView | None


def image_files(folder: Path) -> list[Path]:
    """The images in `folder` (by suffix, sorted by name); other files are left alone."""
    if not folder.is_dir():
        raise CalibrationError(f"--images: {folder} is not a folder")
    files = sorted(p for p in folder.iterdir()
                   if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not files:
        raise CalibrationError(f"--images: no images ({', '.join(IMAGE_SUFFIXES)}) in {folder}")
    return files


def views_from_images(files: list[Path], finder: BoardFinder
                      ) -> tuple[list[Seen], tuple[int, int]]:
    """Each image read as grey and searched for the board; all must have one size."""
    seen, size = [], None
    for path in files:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise CalibrationError(f"--images: cannot read {path} as an image")
        this = (gray.shape[1], gray.shape[0])
        if size is not None and this != size:
            raise CalibrationError(f"--images: {path.name} is {this[0]}x{this[1]} px, the "
                                   f"images before it {size[0]}x{size[1]} (one camera mode)")
        size = this
        seen.append(Seen(path.name, finder.find(gray, path.name)))
    assert size is not None  # image_files gives at least one
    return seen, size


def views_from_camera(frames: Iterator[tuple[float, np.ndarray]], finder: BoardFinder,
                      wanted: int, interval_s: float = LIVE_VIEW_INTERVAL_S,
                      on_view: Callable[[int], None] = lambda n: None
                      ) -> tuple[list[Seen], tuple[int, int]]:
    """Board views from a stream of (t s, grey frame), at least `interval_s` apart (0: every
    frame), until `wanted` views are kept or the stream ends; frames without the board are not
    kept. `on_view(n)` is told each time the n-th view is kept."""
    seen: list[Seen] = []
    size = None
    last_t = -np.inf
    for index, (t, gray) in enumerate(frames):
        size = (gray.shape[1], gray.shape[0])
        if t - last_t < interval_s:
            continue
        view = finder.find(gray, f"frame {index}")
        if view is None:
            continue
        seen.append(Seen(view.name, view))
        last_t = t
        on_view(len(seen))
        if len(seen) >= wanted:
            break
    if size is None:
        raise CalibrationError("--device: the camera gave no frames")
    return seen, size


def camera_source(device: str) -> int | str:
    """--device: an OpenCV device index ("0") or a video file."""
    if device.isdigit():
        return int(device)
    if not Path(device).is_file():
        raise CalibrationError(f"--device: {device!r} is neither a device index nor a video "
                               "file")
    return device


def live_views(device: str, finder: BoardFinder, wanted: int,
               on_view: Callable[[int], None]) -> tuple[list[Seen], tuple[int, int]]:
    source = camera_source(device)
    try:
        frames = opencv_frames(source, realtime=False)
        # A recorded video is every view its maker chose; a live camera repeats itself.
        interval = LIVE_VIEW_INTERVAL_S if isinstance(source, int) else 0.0
        return views_from_camera(frames, finder, wanted, interval, on_view)
    except CameraError as err:
        raise CalibrationError(f"--device: {err}") from None


def report_lines(seen: list[Seen], result: CalibrationResult) -> list[str]:
    """What the command prints: per image its corners, the share of the frame they span and
    its reprojection error; then the fit."""
    width = max([len("image"), *(len(s.name) for s in seen)])
    lines = [f"{'image':<{width}}  corners  coverage  error (px)"]
    errors = iter(result.view_errors_px)
    for item in seen:
        if item.view is None:
            lines.append(f"{item.name:<{width}}        -         -           -  (no board)")
        else:
            lines.append(f"{item.name:<{width}}  {item.view.corners:7d}  "
                         f"{100 * item.view.coverage:6.1f} %  {next(errors):10.3f}")
    fx, fy, cx, cy = result.K[0, 0], result.K[1, 1], result.K[0, 2], result.K[1, 2]
    sx, sy, scx, scy = result.intrinsics_std_px
    cells = f"{COVERAGE_GRID[0]}x{COVERAGE_GRID[1]}"
    lines += [
        f"{len(result.views)} of {len(seen)} views used: RMS reprojection error "
        f"{result.rms_px:.3f} px; corners in {100 * result.frame_coverage:.0f} % of the frame "
        f"({cells} cells)",
        f"fx {fx:.2f} +- {sx:.2f} px   fy {fy:.2f} +- {sy:.2f} px   "
        f"cx {cx:.2f} +- {scx:.2f} px   cy {cy:.2f} +- {scy:.2f} px   "
        f"({result.width}x{result.height})",
        "distortion k1 k2 p1 p2 k3: " + " ".join(f"{v:.5f}" for v in result.dist),
    ]
    if result.rms_px > 1.0:
        lines.append("note: an RMS error over 1 px: check focus, motion blur and that the "
                     "board is flat")
    if result.frame_coverage < 0.5:
        lines.append("note: corners cover under half the frame: add views with the board "
                     "near the edges and corners, where distortion is largest")
    return lines


def camera_file_text(calibration: CameraCalibration) -> str:
    header = ("# A calibrated camera, written by `swarmhive camera calibrate` (docs/hardware.md)."
              "\n# Scenario: camera: {calibration: THIS_FILE}; on the Pi: swarmhive camera-node "
              "--calibration THIS_FILE\n")
    return header + yaml.safe_dump(calibration.model_dump(mode="json"), sort_keys=False,
                                   default_flow_style=None)


def board_png(spec: BoardSpec, dpi: int) -> np.ndarray:
    """The board to print at `dpi` (100 % scale): whole pixels per square, a white margin of
    half a square for the detector's quiet zone."""
    px_per_square = round(spec.square_m * 1000 / MM_PER_INCH * dpi)
    return board_image(spec, px_per_square, margin_px=px_per_square // 2)


def check_output_file(option: str, path: Path) -> None:
    if path.is_dir():
        raise CalibrationError(f"{option}: {path} is a folder; give a file name")
    if not path.parent.is_dir():
        raise CalibrationError(f"{option}: the folder {path.parent} does not exist")


def write_png(path: Path, image: np.ndarray) -> None:
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise CalibrationError(f"--board-png: cannot encode {path.name} as PNG")
    tmp = path.with_name(f".{path.name}.partial")
    try:
        tmp.write_bytes(data.tobytes())
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def run_calibration(board: BoardSpec, out: Path | None, images: Path | None,
                    device: str | None, frames: int, min_views: int,
                    board_png_path: Path | None, dpi: int,
                    say: Callable[[str], None] = print) -> CalibrationResult | None:
    """The command: check everything, find and fit the views, then write the camera file
    (and the board PNG); with only a board PNG asked for, write it. Returns the fit."""
    finder = BoardFinder(board)  # an unknown or too small dictionary is refused here
    for option, path in (("--out", out), ("--board-png", board_png_path)):
        if path is not None:
            check_output_file(option, path)
    printable = board_png(board, dpi) if board_png_path is not None else None
    if images is None and device is None:
        if printable is None:
            raise CalibrationError("give --images DIR or --device INDEX (or only --board-png "
                                   "FILE to print the board)")
        assert board_png_path is not None
        write_png(board_png_path, printable)
        say(f"wrote {board_png_path}: print at 100 % scale, check a square measures "
            f"{board.square_m * 1000:g} mm")
        return None
    if images is not None and device is not None:
        raise CalibrationError("give --images or --device, not both")
    if out is None:
        raise CalibrationError("--out: missing (the camera file to write)")
    started = time.monotonic()
    if images is not None:
        seen, (width, height) = views_from_images(image_files(images), finder)
    else:
        assert device is not None
        seen, (width, height) = live_views(
            device, finder, frames, lambda n: say(f"view {n} of {frames}"))
    views = [s.view for s in seen if s.view is not None]
    result = calibrate(views, width, height, min_views)
    for line in report_lines(seen, result):
        say(line)
    write_text_atomic(out, camera_file_text(result.camera_file(board)))
    if printable is not None and board_png_path is not None:
        write_png(board_png_path, printable)
    say(f"wrote {out} ({time.monotonic() - started:.1f} s)")
    return result
