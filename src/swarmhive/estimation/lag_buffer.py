"""The rewinding lag buffer the predictive estimators share.

Each measurement is applied at its capture time. The estimator keeps the measurements of the
last `EstimatorSpec.lag_buffer_s` with the filter state after each; a measurement that arrives
late and out of order is inserted where it belongs and the later ones are re-applied on top of
it (a rewind, exact, where PX4 keeps a fixed lag). Older than the buffer: dropped, counted in
`too_late`. What a state is and how one measurement moves it is the subclass's (`_apply`).
"""

from __future__ import annotations

import bisect
from abc import abstractmethod
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

import numpy as np

from swarmhive.config import EstimatorSpec
from swarmhive.estimation.base import PlatformEstimator, PlatformMeasurement


class _Timed(Protocol):
    @property
    def t(self) -> float: ...


S = TypeVar("S", bound=_Timed)


@dataclass(frozen=True)
class _Entry(Generic[S]):
    measurement: PlatformMeasurement
    state_after: S
    accepted: bool


class LagBufferEstimator(PlatformEstimator, Generic[S]):
    """A filter whose state after each buffered measurement is kept for rewinds."""

    spec: EstimatorSpec

    def reset(self) -> None:
        self._base: S | None = None  # state before the first buffered measurement
        self._entries: list[_Entry[S]] = []
        self._pruned_rejections = 0
        self.too_late = 0  # measurements older than the lag buffer, dropped unapplied

    @abstractmethod
    def _apply(self, state: S | None, m: PlatformMeasurement) -> tuple[S, bool]:
        """One predict-gate-update step at the measurement's capture time: the new state and
        whether the measurement was accepted (the first one, on `None`, always is)."""

    @property
    def rejections(self) -> int:
        """Measurements the innovation gate rejected (their final verdict after any rewind)."""
        return self._pruned_rejections + sum(not e.accepted for e in self._entries)

    def _newest_state(self) -> S | None:
        return self._entries[-1].state_after if self._entries else self._base

    def update(self, measurement: PlatformMeasurement) -> bool:
        t = measurement.t_capture
        newest = self.newest_time()
        if t < newest - self.spec.lag_buffer_s or (self._base is not None and t < self._base.t):
            self.too_late += 1
            return False
        times = [e.measurement.t_capture for e in self._entries]
        index = bisect.bisect_right(times, t)
        state = self._entries[index - 1].state_after if index > 0 else self._base
        replay = [measurement] + [e.measurement for e in self._entries[index:]]
        del self._entries[index:]
        for m in replay:
            state, accepted = self._apply(state, m)
            self._entries.append(_Entry(m, state, accepted))
        verdict = self._entries[index].accepted
        self._prune()
        return verdict

    def newest_time(self) -> float:
        if self._entries:
            return self._entries[-1].measurement.t_capture
        return self._base.t if self._base is not None else -np.inf

    def _prune(self) -> None:
        horizon = self.newest_time() - self.spec.lag_buffer_s
        while len(self._entries) > 1 and self._entries[0].measurement.t_capture < horizon:
            entry = self._entries.pop(0)
            self._base = entry.state_after
            self._pruned_rejections += not entry.accepted
