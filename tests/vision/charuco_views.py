"""ChArUco board views rendered with the simulator's textured-plane drawing
(`sim.render.draw_textured_plane`) through a known camera: the ground truth of the
calibration tests.

The camera is not the paper's: its principal point is off the image centre, fx != fy, and it
has barrel distortion, so a calibration that assumed any of the nominal model would miss it.
"""

from __future__ import annotations

from itertools import product
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import BoardSpec
from swarmhive.sim.render import distortion_maps, draw_textured_plane
from swarmhive.vision.calibration import board_image
from swarmhive.vision.camera import Camera

WIDTH, HEIGHT = 640, 480
TRUE_K = np.array([[562.0, 0.0, 331.7], [0.0, 548.5, 229.3], [0.0, 0.0, 1.0]])
TRUE_DIST = np.array([-0.08, 0.05, 0.0005, -0.0003, 0.0])
TRUE_CAMERA = Camera(TRUE_K, TRUE_DIST, WIDTH, HEIGHT, 30.0, 0.008)
BOARD = BoardSpec()  # the command's default board
_TEXELS_PER_SQUARE = 64
_MARGIN_PX = 40  # the ideal image's border, for what the barrel distortion pulls in
_WHITE, _BLACK, _BACKGROUND = 210, 30, 120  # a matte print in a lit room
_NOISE_STD = 2.0


def _poses() -> list[tuple[float, float, float, float, float, float]]:
    """(u, v) px the board's centre is seen at, its depth (m) and its tilt about the camera's
    x, y, z (degrees): the four quadrants, each seen tilted two ways, and four views of the
    centre (one square on, three steep), as a calibration guide asks for."""
    poses = []
    tilts = ((30, -30), (30, 30), (-30, -30), (-30, 30))
    for (u, v), (ax, ay) in zip(product((200, 440), (160, 320)), tilts, strict=True):
        poses.append((u, v, 0.34, ax, ay, 0))
        poses.append((u, v, 0.38, -0.7 * ax, -0.7 * ay, 15))
    poses += [(320, 240, 0.30, 0, 0, 0), (320, 240, 0.36, 45, 0, 0),
              (320, 240, 0.36, 0, 45, 90), (320, 240, 0.36, -45, 0, 0)]
    return poses


POSES = _poses()


def render_views(camera: Camera = TRUE_CAMERA, board: BoardSpec = BOARD, seed: int = 0,
                 poses=POSES) -> list[np.ndarray]:
    """Grey frames (H, W) uint8 of `board` seen by `camera` at `poses`, with sensor noise."""
    texture = board_image(board, _TEXELS_PER_SQUARE).astype(np.float32)
    texture = np.rint(_BLACK + texture * ((_WHITE - _BLACK) / 255.0)).astype(np.uint8)
    texel_m = board.square_m / _TEXELS_PER_SQUARE
    board_from_texel = np.array([[texel_m, 0.0, 0.5 * texel_m], [0.0, texel_m, 0.5 * texel_m],
                                 [0.0, 0.0, 1.0]])
    centre = np.array([0.5 * board.squares_x * board.square_m,
                       0.5 * board.squares_y * board.square_m, 0.0])
    padded_k = camera.K + [[0, 0, _MARGIN_PX], [0, 0, _MARGIN_PX], [0, 0, 0]]
    maps = distortion_maps(camera, _MARGIN_PX)
    size = (camera.width + 2 * _MARGIN_PX, camera.height + 2 * _MARGIN_PX)
    rng = np.random.default_rng(seed)
    frames = []
    for u, v, depth, ax, ay, az in poses:
        rotation = Rotation.from_euler("xyz", [ax, ay, az], degrees=True).as_matrix()
        position = np.linalg.solve(camera.K, [u, v, 1.0]) * depth - rotation @ centre
        ideal = np.full((size[1], size[0]), _BACKGROUND, np.uint8)
        draw_textured_plane(ideal, texture, padded_k, rotation, position, board_from_texel,
                            (0, 0, size[0], size[1]), 3)
        frame = cv2.remap(ideal, *maps, cv2.INTER_LINEAR).astype(np.float64)
        frame += rng.normal(0.0, _NOISE_STD, frame.shape)
        frames.append(np.clip(np.rint(frame), 0, 255).astype(np.uint8))
    return frames


def write_views(folder: Path, frames: list[np.ndarray]) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for index, frame in enumerate(frames):
        path = folder / f"view_{index:02d}.png"
        assert cv2.imwrite(str(path), frame)
        paths.append(path)
    return paths
