"""How long a watchdog has been awake: its own stall is not the silence of what it watches.

A watchdog that checks a stream (motion capture, a radio link, the leader's camera) every few
milliseconds measures silence as the time since the last message. If the watchdog's own process
is frozen or starved for 0.4 s, every stream looks silent when it wakes, although the messages
may be waiting in a socket, or (software in the loop) the simulated world froze with it. An
`AwakeClock` counts a gap between two of its own checks longer than `max_gap_s` as `max_gap_s`
only: silence is measured on the time the watchdog lived through, so a real outage is still
caught after its timeout of awake time, and a freeze of the watchdog itself is not.

The frozen time is kept as intervals, so that a message captured *before* a stall is not
charged with it: on waking, the first message read may be the one captured just before the
freeze (the socket's I/O thread was frozen too, and the backlog arrives a tick later), and its
age is the stall, not silence. Each gap's frozen part is placed at its end, after the
`max_gap_s` the watchdog is allowed between checks.
"""

from __future__ import annotations

import bisect

import numpy as np

_KEPT_INTERVALS = 256  # stalls remembered; an older `since` is charged only the kept ones


class AwakeClock:
    def __init__(self, max_gap_s: float):
        self.max_gap_s = max_gap_s
        self.frozen_s = 0.0  # total time lost to the watchdog's own stalls, s
        self._last_t: float | None = None
        # each stall's frozen part [start, end] (s), with the frozen time before it
        self._starts: list[float] = []
        self._ends: list[float] = []
        self._frozen_before: list[float] = []

    def tick(self, t: float) -> None:
        """Call once per check, at its time t (s)."""
        if self._last_t is not None:
            frozen = t - self._last_t - self.max_gap_s
            if frozen > 0.0:
                self._starts.append(t - frozen)
                self._ends.append(t)
                self._frozen_before.append(self.frozen_s)
                self.frozen_s += frozen
                if len(self._starts) > _KEPT_INTERVALS:
                    del self._starts[0], self._ends[0], self._frozen_before[0]
        self._last_t = t if self._last_t is None else max(t, self._last_t)

    def frozen_since(self, since: float) -> float:
        """Frozen time (s) from `since` to the latest check."""
        k = bisect.bisect_right(self._starts, since)
        if k == 0:
            return self.frozen_s - (self._frozen_before[0] if self._starts else self.frozen_s)
        k -= 1
        through = self._frozen_before[k] + min(since - self._starts[k],
                                               self._ends[k] - self._starts[k])
        return self.frozen_s - through

    def silence(self, t, since):
        """Awake time (s) from `since` (a time or an array of times) to t, the latest check."""
        if np.ndim(since) == 0:
            return float(t) - float(since) - self.frozen_since(float(since))
        since = np.asarray(since, dtype=float)
        if not self._starts:
            return np.subtract(t, since)
        starts, ends = np.array(self._starts), np.array(self._ends)
        before = np.array(self._frozen_before)
        k = np.searchsorted(starts, since, side="right") - 1
        kk = np.maximum(k, 0)
        through = np.where(k >= 0, before[kk] + np.minimum(since - starts[kk],
                                                           ends[kk] - starts[kk]), before[0])
        return np.subtract(t, since) - (self.frozen_s - through)
