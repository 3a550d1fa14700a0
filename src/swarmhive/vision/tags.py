"""The tag36h11 bitmap and the tag's fixed pose on the platform.

Tag frame as AprilTag 3 (apriltag_pose.h, and what pupil-apriltags' `pose_R`, `pose_t` return):
origin at the tag centre, x to the right and y down as the tag is seen from the front, z *into*
the tag (away from a viewer in front of it). Corners in detection order are, in tag-frame
coordinates with s = tag_size / 2: (-s, +s), (+s, +s), (+s, -s), (-s, -s), i.e. bottom-left,
bottom-right, top-right, top-left as seen. `tests/vision/test_tags.py` checks this convention
against pupil-apriltags on rendered frames.

Size: `TagSpec.size_m` is the edge of the black square (AprilTag's tag_size, docs/architecture.md);
the printed tag with its white border is 10/8 of that.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import TagSpec
from swarmhive.geometry import Pose

# tag36h11 layout: 6x6 data bits inside a 1-cell black border (8 cells = tag_size) inside a
# 1-cell white border (10 cells in all). AprilTag's tag36h11.c: width_at_border 8, total 10.
CELLS_BLACK = 8
CELLS_TOTAL = 10

# Platform frame (x forward, y left, z up) from the tag frame, for a tag standing upright and
# facing backward (-x of the platform): tag x (right, as seen from behind the robot) is
# platform -y, tag y (down) is platform -z, tag z (into the tag) is platform +x.
PLATFORM_FROM_TAG = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def tag_in_platform(tag: TagSpec) -> Pose:
    """The tag's pose in the platform frame (origin at the pad centre on the pad surface).
    The renderer and `platform_from_detection` both use this one transform."""
    return Pose(np.asarray(tag.position_m, dtype=float), Rotation.from_matrix(PLATFORM_FROM_TAG))


def tag_corners_tag_frame(tag_size_m: float) -> np.ndarray:
    """The black square's corners (4, 3) in the tag frame, in AprilTag's detection order."""
    s = 0.5 * tag_size_m
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])


@lru_cache(maxsize=64)
def tag36h11_cells(tag_id: int) -> np.ndarray:
    """The 10x10 cell bitmap (uint8, 1 white, 0 black) of tag36h11 `tag_id`, white border
    included, row 0 at the top of the tag as seen from the front (tag frame y down).

    The bits come from OpenCV's DICT_APRILTAG_36h11, which holds the family's 587 codes; OpenCV
    draws the marker rotated by 180 degrees from AprilTag's canonical orientation (checked
    against the published code 0x0000000d7e00984b of id 0 with tag36h11.c's bit layout), so we
    rotate it back. The corner order of pupil-apriltags' detections confirms it (tests).
    """
    if not 0 <= tag_id < 587:
        raise ValueError(f"tag36h11 has ids 0..586, not {tag_id}")
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    black_square = dictionary.generateImageMarker(tag_id, CELLS_BLACK, borderBits=1)
    cells = np.ones((CELLS_TOTAL, CELLS_TOTAL), dtype=np.uint8)
    cells[1:-1, 1:-1] = np.rot90(black_square // 255, 2)
    return cells


@lru_cache(maxsize=64)
def tag36h11_texture(tag_id: int, texels_per_cell: int) -> np.ndarray:
    """The tag bitmap (uint8, 255 white, 0 black) at `texels_per_cell` texels per cell."""
    cells = tag36h11_cells(tag_id)
    texture = np.kron(cells, np.ones((texels_per_cell, texels_per_cell), dtype=np.uint8))
    texture = (texture * 255).astype(np.uint8)
    texture.setflags(write=False)
    return texture
