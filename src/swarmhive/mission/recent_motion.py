"""Whether the platform's last moments went as the estimator expected: the check a descent
begins on.

The descent takes about half a second and the fall after the cut another tenth; a swarm
that starts it while the robot brakes, stops or changes its turn lands where the estimator
carried the pad, not where the pad went. During the descent the ground station compares
each fix with the estimator's prediction from the descent's start (`_manoeuvred`); this is
the same test looking back before the descent begins: the estimate as it stood
`window_s` ago, carried forward on its own motion model (constant speed along a heading
that turns at its yaw rate, the coordinated turn the Kalman filter predicts with), against
every decoded fix since. A robot whose last `window_s` of motion the estimate foresaw to
within `limit_m` gets the descent; one that manoeuvred in that time does not, until its new
motion has lasted a window.

The references are the estimator's estimates, not copies of the estimator: a copy costs half
a millisecond, an estimate a few tens of microseconds, and one is taken every
`_REFERENCE_EVERY_S`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from swarmhive.estimation import PlatformEstimate, PlatformMeasurement
from swarmhive.geometry import coordinated_turn_xy

_REFERENCE_EVERY_S = 0.1  # how often a reference estimate is kept (s)


@dataclass(frozen=True)
class _Reference:
    t: float
    x: float
    y: float
    vx: float
    vy: float
    yaw_rate: float

    def predict(self, t: float) -> tuple[float, float]:
        """The pad's horizontal position at `t`, carried on the coordinated turn."""
        return coordinated_turn_xy(self.x, self.y, self.vx, self.vy, self.yaw_rate, t - self.t)


class RecentMotion:
    """References of the platform estimate and the decoded fixes since, over the last
    `window_s` and a little more; `steady(t)` asks whether they agree."""

    def __init__(self, window_s: float, limit_m: float, in_a_row: int):
        self.window_s = float(window_s)
        self.limit_m = float(limit_m)
        self.in_a_row = int(in_a_row)
        self._references: deque[_Reference] = deque()
        self._fixes: deque[tuple[float, float, float]] = deque()  # (t_capture, x, y)

    def clear(self) -> None:
        """Forget everything (the track was lost, or the estimator restarted)."""
        self._references.clear()
        self._fixes.clear()

    def record(self, t: float, fixes: list[PlatformMeasurement],
               estimate_now: Callable[[], PlatformEstimate]) -> None:
        """This tick's decoded fixes, and the estimate at `t` (`estimate_now()`, asked for only
        every _REFERENCE_EVERY_S and kept while it is valid)."""
        for fix in fixes:
            self._fixes.append((fix.t_capture, float(fix.position[0]), float(fix.position[1])))
        if not self._references or t - self._references[-1].t >= _REFERENCE_EVERY_S:
            estimate = estimate_now()
            if estimate.valid:
                px, py = estimate.position[:2].tolist()
                vx, vy = estimate.velocity[:2].tolist()
                self._references.append(_Reference(t, px, py, vx, vy, float(estimate.yaw_rate)))
        # Keep the newest reference at least a window old, and the fixes after it.
        horizon = t - self.window_s
        while len(self._references) > 1 and self._references[1].t <= horizon:
            self._references.popleft()
        oldest = self._references[0].t if self._references else horizon
        while self._fixes and self._fixes[0][0] < oldest:
            self._fixes.popleft()

    def steady(self, t: float) -> bool:
        """Whether the estimate of `window_s` ago (or older) foresaw every decoded fix since:
        never `in_a_row` of them in a row farther than `limit_m`. False while the track is
        younger than a window or without a fix after the reference."""
        if not self._references or self._references[0].t > t - self.window_s:
            return False
        reference = self._references[0]
        run, seen = 0, 0
        for t_capture, x, y in self._fixes:
            if t_capture <= reference.t:
                continue
            seen += 1
            px, py = reference.predict(t_capture)
            run = run + 1 if math.hypot(x - px, y - py) > self.limit_m else 0
            if run >= self.in_a_row:
                return False
        return seen > 0
