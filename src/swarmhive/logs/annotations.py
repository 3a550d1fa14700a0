"""The leader camera's image annotations: what the vision pipeline found in each logged frame.

One foxglove.ImageAnnotations per logged camera frame, stamped with the frame's capture time
(the Image panel matches them to the frame by timestamp): the tag's outline through its four
corners (green when AprilTag decoded it, orange when the optical flow carried it through a
missed detection), its first corner (AprilTag order) marked by a circle, the region of
interest the detector searched (blue; none when it searched the whole frame) and a line of
text with the state.

Pixels: the pipeline uses OpenCV's convention (a pixel's centre at integer coordinates),
Foxglove puts the origin at the top-left corner of the top-left pixel, so corners move by half
a pixel; the region of interest is a box of whole pixels (x1, y1 exclusive), its edges the
same numbers in both.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from foxglove.messages import (
    CircleAnnotation,
    Color,
    ImageAnnotations,
    Point2,
    PointsAnnotation,
    PointsAnnotationType,
    TextAnnotation,
    Timestamp,
)


class Track(Protocol):
    """What the annotations read of a tracked tag: a vision.tracker.TrackResult, or the same
    fields of a detection the leader's camera node sent (logs.hardware_topics)."""

    @property
    def tag_id(self) -> int: ...
    @property
    def corners_px(self) -> np.ndarray: ...
    @property
    def predicted(self) -> bool: ...
    @property
    def mode(self) -> str: ...

OPENCV_TO_FOXGLOVE_PX = 0.5
_DECODED = Color(r=0.1, g=0.9, b=0.2, a=1.0)
_CARRIED = Color(r=1.0, g=0.6, b=0.0, a=1.0)
_ROI = Color(r=0.2, g=0.6, b=1.0, a=1.0)
_TEXT = Color(r=1.0, g=1.0, b=1.0, a=1.0)
_TEXT_BACKGROUND = Color(r=0.0, g=0.0, b=0.0, a=0.6)


def tracking_state(track: Track | None) -> str:
    """"detected" (decoded by AprilTag), "flow-carried" or "no tag"."""
    if track is None:
        return "no tag"
    return "flow-carried" if track.predicted else "detected"


def _points(xy) -> list[Point2]:
    return [Point2(x=float(x), y=float(y)) for x, y in np.asarray(xy, float).tolist()]


def image_annotations(stamp: Timestamp, track: Track | None,
                      roi_px: tuple[int, int, int, int] | None,
                      size_px: tuple[int, int]) -> ImageAnnotations:
    """The annotations of one frame: `track` the tracker's result (None: no tag), `roi_px`
    (x0, y0, x1, y1) the region the detector searched (None: the whole frame), `size_px`
    (width, height) to clip it to."""
    points, circles = [], []
    state = tracking_state(track)
    if roi_px is not None:
        width, height = size_px
        x0, y0 = max(roi_px[0], 0), max(roi_px[1], 0)
        x1, y1 = min(roi_px[2], width), min(roi_px[3], height)
        points.append(PointsAnnotation(
            timestamp=stamp, type=PointsAnnotationType.LineLoop,
            points=_points([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
            outline_color=_ROI, thickness=1.0))
    if track is not None:
        color = _CARRIED if track.predicted else _DECODED
        corners = np.asarray(track.corners_px, float) + OPENCV_TO_FOXGLOVE_PX
        points.append(PointsAnnotation(timestamp=stamp, type=PointsAnnotationType.LineLoop,
                                       points=_points(corners), outline_color=color,
                                       thickness=2.0))
        first = corners[0]
        circles.append(CircleAnnotation(timestamp=stamp,
                                        position=Point2(x=float(first[0]), y=float(first[1])),
                                        diameter=8.0, thickness=2.0, outline_color=color))
        label = f"tag {track.tag_id} {state} ({track.mode})"
    else:
        label = f"{state} (full-frame search)" if roi_px is None else state
    texts = [TextAnnotation(timestamp=stamp, position=Point2(x=8.0, y=24.0), text=label,
                            font_size=16.0, text_color=_TEXT, background_color=_TEXT_BACKGROUND)]
    return ImageAnnotations(timestamp=stamp, circles=circles, points=points, texts=texts)
