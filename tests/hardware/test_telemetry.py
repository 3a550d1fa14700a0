"""The drones' state-log rate in a lab flight's telemetry: read on the loop's ticks, counted
over a trailing window so a packet a few milliseconds late does not read as a dead link."""

from __future__ import annotations

import numpy as np

from swarmhive.hardware.telemetry import LOG_RATE_WINDOW_S, TELEMETRY_PERIOD_S, LogRate


def _received(arrivals: np.ndarray, t: float) -> np.ndarray:
    return np.array([np.count_nonzero(a <= t) for a in arrivals], float)


def test_a_10_hz_log_read_every_tenth_of_a_second_reads_10_hz_through_its_jitter() -> None:
    rng = np.random.default_rng(0)
    # Three drones logging at 10 Hz, each packet 0-40 ms late (a loaded machine's UDP path),
    # read on a 10 Hz schedule: one period's count alone is 0, 1 or 2.
    sent = np.arange(0.0, 12.0, 0.1)
    arrivals = sent + rng.uniform(0.0, 0.04, (3, sent.size))
    rate = LogRate()
    polls = np.arange(0.02, 12.0, TELEMETRY_PERIOD_S)  # in the middle of the jitter
    readings = np.array([rate(t, _received(arrivals, t)) for t in polls])
    assert np.isnan(readings[0]).all(), "the first reading has nothing to compare with"
    settled = readings[polls >= LOG_RATE_WINDOW_S + 0.1]
    assert settled.min() >= 8.0 and settled.max() <= 12.0, (settled.min(), settled.max())
    # Each reading is the count over the window it names, not a mean of rates.
    t = polls[-1]
    window_start = polls[polls <= t - LOG_RATE_WINDOW_S][-1]
    expected = (_received(arrivals, t) - _received(arrivals, window_start)) / (t - window_start)
    np.testing.assert_allclose(readings[-1], expected)


def test_a_silent_drone_reads_zero_and_a_new_flights_counters_start_over() -> None:
    rate = LogRate()
    for t in np.arange(0.0, 2.0, 0.1):
        reading = rate(t, np.array([10 * t, 5.0]))  # the second drone stopped logging
    np.testing.assert_allclose(reading, [10.0, 0.0], atol=1e-9)
    # The same instant read again is the same window, not a new flight.
    np.testing.assert_allclose(rate(t, np.array([10 * t, 5.0])), [10.0, 0.0], atol=1e-9)
    # The links re-made for the next trial count from zero: no negative rate.
    assert np.isnan(rate(2.0, np.array([0.0, 0.0]))).all()
    assert np.all(rate(2.5, np.array([5.0, 5.0])) == 10.0)
