"""Campaign metrics: landing RMSE per drone and condition, success, separation, as in Table I."""

from __future__ import annotations

import hashlib
from collections import defaultdict

import numpy as np
from numpy.typing import ArrayLike

SAFE_LANDING_M = 0.15  # the paper counts a landing safe within 15 cm (section IV-C)

WILSON_Z95 = 1.959964  # two-sided 95 % standard-normal quantile
BOOTSTRAP_RESAMPLES = 2000

# Table I of the paper: landing RMSE in cm, 10 trials per cell, by robot speed in m/s.
PAPER_TABLE_I = {
    "leader": {0.0: 3.97, 0.5: 5.96, 1.0: 8.21, 1.5: 8.56},
    "follower_2L": {0.0: 4.83, 0.5: 6.03, 1.0: 9.27, 1.5: 8.83},
    "follower_3R": {0.0: 4.53, 0.5: 7.00, 1.0: 8.32, 1.5: 9.19},
    "mean": {0.0: 4.44, 0.5: 6.33, 1.0: 8.60, 1.5: 8.86},
}


def trial_succeeded(trial: dict) -> bool:
    """Landed on the pad, every drone within the paper's 15 cm, and no collision."""
    if trial.get("outcome") != "landed" or trial.get("collisions", 0) > 0:
        return False
    errors = [d["landing_error_m"] for d in trial["drones"]]
    return all(e is not None and e <= SAFE_LANDING_M for e in errors)


def _rmse_cm(errors_m: list[float]) -> float | None:
    if not errors_m:
        return None
    return float(np.sqrt(np.mean(np.square(errors_m))) * 100.0)


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z95) -> list[float]:
    """Wilson score interval of a success proportion.

    In: `successes` out of `trials` (counts, 0 <= successes <= trials) and the normal quantile
    `z` (1.959964 for 95 %). Out: `[lo, hi]` as fractions in [0, 1] (not percent). With no
    trials nothing is known: `[0.0, 1.0]`.
    """
    if trials <= 0:
        return [0.0, 1.0]
    if not 0 <= successes <= trials:
        raise ValueError(f"{successes} successes out of {trials} trials")
    n = float(trials)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # the bounds are exactly 0 at 0 successes and exactly 1 at all successes (the formula's
    # value; floating point would give 1e-16 off)
    lo = 0.0 if successes == 0 else float(max(0.0, centre - half))
    hi = 1.0 if successes == trials else float(min(1.0, centre + half))
    return [lo, hi]


def condition_seed(method: str, speed: float, drone: str) -> int:
    """A 64-bit seed for a summary row's bootstrap, from its (method, speed in m/s, drone):
    the same for the same row on every run and machine, whatever order rows are computed in
    (a hash of the row's key, not Python's salted `hash`)."""
    key = f"{method}|{float(speed)!r}|{drone}".encode()
    return int.from_bytes(hashlib.sha256(key).digest()[:8], "little")


def percentile_interval(samples: np.ndarray) -> list[float]:
    lo, hi = np.percentile(samples, [2.5, 97.5])
    return [float(lo), float(hi)]


def bootstrap_rmse_ci(errors_m: ArrayLike, seed: int,
                      resamples: int = BOOTSTRAP_RESAMPLES) -> list[float]:
    """Percentile bootstrap 95 % interval of the RMSE of landing errors.

    In: the landing errors in metres (one per landing; the sample whose RMSE is reported) and
    the seed of a numpy Generator. The errors are resampled with replacement `resamples`
    times, the RMSE of each resample taken, and the 2.5th and 97.5th percentiles of those
    RMSEs returned as `[lo, hi]` in cm (the unit of `rmse_cm`). The errors are sorted first, so
    the interval depends on the seed and the errors, not their order. Raises ValueError on no
    errors.
    """
    errors = np.asarray(errors_m, dtype=float)
    if errors.ndim != 1 or errors.size == 0:
        raise ValueError("bootstrap of an RMSE needs at least one landing error")
    errors = np.sort(errors)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, errors.size, size=(resamples, errors.size))
    rmse_cm = np.sqrt(np.mean(np.square(errors)[picks], axis=1)) * 100.0
    return percentile_interval(rmse_cm)


def bootstrap_mean_rmse_ci(errors_m: ArrayLike, seed: int,
                           resamples: int = BOOTSTRAP_RESAMPLES) -> list[float]:
    """Percentile bootstrap 95 % interval of the `mean` row's RMSE: the mean over drones of
    each drone's RMSE, resampling whole trials so a trial's drones stay together.

    In: a (trials x drones) array of landing errors in metres, NaN where that drone has no
    landing error in that trial; every trial (row) must hold at least one error. Each resample
    draws trials with replacement, takes each drone's RMSE over its errors in those trials,
    and averages the drones that have one (a drone with no error in the resample is left out,
    as the `mean` row leaves out a drone with a null RMSE). Out: `[lo, hi]` in cm. The trials
    are sorted first, so the interval does not depend on their order.
    """
    errors = np.asarray(errors_m, dtype=float)
    if errors.ndim != 2 or errors.shape[0] == 0:
        raise ValueError("bootstrap of the mean RMSE needs at least one trial")
    key = np.where(np.isnan(errors), np.inf, errors)
    errors = errors[np.lexsort(key.T[::-1])]
    has = np.isfinite(errors)
    if not np.all(has.any(axis=1)):
        raise ValueError("every trial must hold at least one landing error")
    squares = np.square(np.where(has, errors, 0.0))
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, errors.shape[0], size=(resamples, errors.shape[0]))
    sums = squares[picks].sum(axis=1)  # (resamples, drones)
    counts = has[picks].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_drone_cm = np.sqrt(sums / counts) * 100.0  # NaN where a drone has no landing
    valid = counts > 0
    mean_cm = np.where(valid, per_drone_cm, 0.0).sum(axis=1) / valid.sum(axis=1)
    return percentile_interval(mean_cm)


def summarise(trials: list[dict]) -> list[dict]:
    """The `summary` of results.json: one row per (method, speed, drone), plus a `mean` row.

    RMSE is over the drones that landed on the pad; a trial where a drone did not land counts
    against the success rate, not the RMSE (as in the paper, which reports RMSE of landings).
    The `mean` row is the mean of the per-drone RMSEs, as the paper's mean row is.

    Each row also carries `success_rate_ci95` (Wilson 95 % score interval of the condition's
    successful trials over its trials, as fractions) and `rmse_ci95_cm` (percentile bootstrap
    95 % interval of `rmse_cm`, in cm, null when `rmse_cm` is; per drone it resamples that
    drone's landing errors, for `mean` it resamples trials; seeded from the row's method,
    speed and drone, so results.json is reproducible).
    """
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for trial in trials:
        groups[(trial["method"], float(trial["platform_speed_mps"]))].append(trial)
    rows = []
    for (method, speed), group in sorted(groups.items()):
        names = _drone_names(group)
        successes = int(sum(trial_succeeded(t) for t in group))
        success = successes / len(group)
        success_ci = wilson_interval(successes, len(group))
        completed = [t for t in group if t.get("outcome") != "error"]
        separations = [t["min_separation_m"] for t in completed]
        extra = {
            "collisions": int(sum(t.get("collisions", 0) for t in completed)),
            "min_separation_m": float(min(separations)) if separations else None,
            "errors": int(sum(t.get("outcome") == "error" for t in group)),
        }
        per_drone = []
        for name in names:
            errors = [d["landing_error_m"] for t in completed for d in t["drones"]
                      if d["name"] == name and d["landing_error_m"] is not None]
            rmse = _rmse_cm(errors)
            per_drone.append(rmse)
            rmse_ci = (None if rmse is None else
                       bootstrap_rmse_ci(errors, condition_seed(method, speed, name)))
            rows.append({"method": method, "platform_speed_mps": speed, "drone": name,
                         "rmse_cm": rmse, "rmse_ci95_cm": rmse_ci, "success_rate": success,
                         "success_rate_ci95": success_ci, "trials": len(group),
                         "landed": len(errors), **extra})
        valid = [r for r in per_drone if r is not None]
        table = _error_table(completed, names)
        mean_ci = (bootstrap_mean_rmse_ci(table, condition_seed(method, speed, "mean"))
                   if valid else None)
        rows.append({"method": method, "platform_speed_mps": speed, "drone": "mean",
                     "rmse_cm": float(np.mean(valid)) if valid else None,
                     "rmse_ci95_cm": mean_ci, "success_rate": success,
                     "success_rate_ci95": success_ci, "trials": len(group), **extra})
    return rows


def _drone_names(group: list[dict]) -> list[str]:
    for trial in group:
        if trial.get("drones"):
            return [d["name"] for d in trial["drones"]]
    return []


def _error_table(trials: list[dict], names: list[str]) -> np.ndarray:
    """(trials x drones) landing errors in metres, NaN where none, of the trials that hold at
    least one: the trials the per-drone RMSEs are computed from."""
    rows = []
    for trial in trials:
        by_name = {d["name"]: d["landing_error_m"] for d in trial.get("drones") or []}
        row = [np.nan if by_name.get(n) is None else float(by_name[n]) for n in names]
        if any(np.isfinite(row)):
            rows.append(row)
    return np.array(rows, dtype=float).reshape(len(rows), len(names))
