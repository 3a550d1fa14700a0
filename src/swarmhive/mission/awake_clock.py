"""How long a watchdog has been awake: its own stall is not the silence of what it watches.

A watchdog that checks a stream (motion capture, a radio link, the leader's camera) every few
milliseconds measures silence as the time since the last message. If the watchdog's own process
is frozen or starved for 0.4 s, every stream looks silent when it wakes, although the messages
may be waiting in a socket, or (software in the loop) the simulated world froze with it. An
`AwakeClock` counts a gap between two of its own checks longer than `max_gap_s` as `max_gap_s`
only: silence is measured on the time the watchdog lived through, so a real outage is still
caught after its timeout of awake time, and a freeze of the watchdog itself is not.
"""

from __future__ import annotations

import numpy as np


class AwakeClock:
    def __init__(self, max_gap_s: float):
        self.max_gap_s = max_gap_s
        self.frozen_s = 0.0  # total time lost to the watchdog's own stalls, s
        self._last_t: float | None = None

    def tick(self, t: float) -> None:
        """Call once per check, at its time t (s)."""
        if self._last_t is not None:
            self.frozen_s += max(0.0, t - self._last_t - self.max_gap_s)
        self._last_t = t if self._last_t is None else max(t, self._last_t)

    def silence(self, t, since, frozen_at_since):
        """Awake time (s) from `since` to t; `frozen_at_since` is `frozen_s` as it was when
        `since` was recorded (scalars or arrays over streams)."""
        return np.subtract(t, since) - (self.frozen_s - np.asarray(frozen_at_since))
