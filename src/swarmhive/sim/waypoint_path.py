"""A robot path through waypoints: straight legs joined by circular fillets of one radius, as a
differential drive follows a route it is given, then straight on past the last waypoint.

The geometry is a closed-form function of the distance driven, like the other paths in
sim.robot: the legs and fillets are laid out once as segments, each a line or an arc, and a
distance maps to its segment by bisection. The robot starts at the first point (the origin),
heading along the first leg.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from swarmhive.geometry import fillet_tangent_lengths, polyline_corners


class WaypointPath:
    """`geometry(s)`: position (x, y), heading and signed curvature at distance s along the
    route from `points[0]` through `points[1:]` with fillets of `radius_m`."""

    def __init__(self, points: np.ndarray, radius_m: float):
        points = np.asarray(points, dtype=float)
        lengths, headings, turns = polyline_corners(points)
        tangents = np.concatenate([[0.0], fillet_tangent_lengths(turns, radius_m), [0.0]])
        # Segments as (start distance, start x, start y, start heading, curvature).
        self._segments: list[tuple[float, float, float, float, float]] = []
        s = 0.0
        for leg in range(len(lengths)):
            heading = float(headings[leg])
            direction = np.array([math.cos(heading), math.sin(heading)])
            start = points[leg] + tangents[leg] * direction
            self._segments.append((s, float(start[0]), float(start[1]), heading, 0.0))
            s += float(lengths[leg] - tangents[leg] - tangents[leg + 1])
            if leg < len(turns):  # the fillet into the next leg
                corner_in = points[leg + 1] - tangents[leg + 1] * direction
                turn = float(turns[leg])
                curvature = math.copysign(1.0 / radius_m, turn) if turn != 0.0 else 0.0
                self._segments.append((s, float(corner_in[0]), float(corner_in[1]), heading,
                                       curvature))
                s += abs(turn) * radius_m
        self._starts = [segment[0] for segment in self._segments]

    def geometry(self, s: float) -> tuple[float, float, float, float]:
        index = max(0, bisect.bisect_right(self._starts, s) - 1)
        s0, x0, y0, heading0, curvature = self._segments[index]
        along = s - s0
        if curvature == 0.0:
            return (x0 + along * math.cos(heading0), y0 + along * math.sin(heading0), heading0,
                    0.0)
        heading = heading0 + curvature * along
        x = x0 + (math.sin(heading) - math.sin(heading0)) / curvature
        y = y0 - (math.cos(heading) - math.cos(heading0)) / curvature
        return x, y, heading, curvature
