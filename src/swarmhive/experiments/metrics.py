"""Campaign metrics: landing RMSE per drone and condition, success, separation, as in Table I."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

SAFE_LANDING_M = 0.15  # the paper counts a landing safe within 15 cm (section IV-C)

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


def summarise(trials: list[dict]) -> list[dict]:
    """The `summary` of results.json: one row per (method, speed, drone), plus a `mean` row.

    RMSE is over the drones that landed on the pad; a trial where a drone did not land counts
    against the success rate, not the RMSE (as in the paper, which reports RMSE of landings).
    The `mean` row is the mean of the per-drone RMSEs, as the paper's mean row is.
    """
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for trial in trials:
        groups[(trial["method"], float(trial["platform_speed_mps"]))].append(trial)
    rows = []
    for (method, speed), group in sorted(groups.items()):
        names = _drone_names(group)
        success = float(np.mean([trial_succeeded(t) for t in group]))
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
            rows.append({"method": method, "platform_speed_mps": speed, "drone": name,
                         "rmse_cm": rmse, "success_rate": success, "trials": len(group),
                         "landed": len(errors), **extra})
        valid = [r for r in per_drone if r is not None]
        rows.append({"method": method, "platform_speed_mps": speed, "drone": "mean",
                     "rmse_cm": float(np.mean(valid)) if valid else None,
                     "success_rate": success, "trials": len(group), **extra})
    return rows


def _drone_names(group: list[dict]) -> list[str]:
    for trial in group:
        if trial.get("drones"):
            return [d["name"] for d in trial["drones"]]
    return []
