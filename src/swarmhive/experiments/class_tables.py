"""Results by class of condition, for randomized campaigns: one table per class kind (the
robot's path, the swarm's start, a robot that stops for good), a row per class and method.

A randomized trial's `classes` (trial.json) say what its drawn world was; grouping by them
shows where a method fails, which a campaign's per-speed table averages away. Each row: the
trials, the success rate with its Wilson 95 % interval, the RMSE over every landing of the
class (cm, with a percentile bootstrap 95 % interval over trials), and how the rest ended.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from swarmhive.experiments.metrics import (
    SAFE_LANDING_M,
    percentile_interval,
    trial_succeeded,
    wilson_interval,
)

# (trial.json classes key, the table's title)
CLASS_KINDS = (("path", "path"), ("start", "the swarm's start"),
               ("stops_for_good", "a robot that stops for good"))
BOOTSTRAP_RESAMPLES = 2000


def _landing_errors(trial: dict) -> list[float]:
    if trial.get("outcome") == "error":
        return []
    return [d["landing_error_m"] for d in trial["drones"] if d["landing_error_m"] is not None]


def _rmse_cell(group: list[dict], seed: int) -> str:
    """Pooled RMSE of the group's landings, its interval from resampling trials (a trial's
    landings are not independent of each other)."""
    per_trial = [np.square(_landing_errors(t)) for t in group]
    per_trial = [e for e in per_trial if len(e)]
    if not per_trial:
        return "n/a"
    rmse = 100.0 * float(np.sqrt(np.mean(np.concatenate(per_trial))))
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(BOOTSTRAP_RESAMPLES):
        picked = rng.integers(len(per_trial), size=len(per_trial))
        samples.append(np.sqrt(np.mean(np.concatenate([per_trial[k] for k in picked]))))
    low, high = percentile_interval(100.0 * np.asarray(samples))
    return f"{rmse:.2f} [{low:.1f}, {high:.1f}]"


def class_tables_markdown(trials: list[dict], methods: list[str]) -> str:
    """The class tables of `trials` (every speed together), or "" when no trial carries
    drawn classes (a campaign on a fixed world: its per-speed table says it all)."""
    if not any("drawn" in t and "classes" in t for t in trials):
        return ""
    lines = ["\n## By class of the drawn world (every speed together)\n"]
    for key, title in CLASS_KINDS:
        groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
        for trial in trials:
            if "classes" in trial:
                groups[(str(trial["classes"][key]).lower(), trial["method"])].append(trial)
        lines.append(f"### By {title}\n")
        lines.append(f"| {key} | method | trials | success (landed, all within "
                     f"{SAFE_LANDING_M * 100:.0f} cm), Wilson 95 % | RMSE of the landings, "
                     "bootstrap 95 % (cm) | aborted | crashed | timed out | collisions | raised |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|")
        classes = sorted({c for c, _ in groups})
        for index, value in enumerate(classes):
            for method in methods:
                group = groups.get((value, method), [])
                if not group:
                    continue
                wins = sum(trial_succeeded(t) for t in group)
                low, high = wilson_interval(wins, len(group))
                outcomes = [t.get("outcome") for t in group]
                lines.append(
                    f"| {value} | {method} | {len(group)} | {100 * wins / len(group):.0f} % "
                    f"[{100 * low:.0f}, {100 * high:.0f}] | "
                    f"{_rmse_cell(group, seed=index * 1000 + methods.index(method))} | "
                    f"{outcomes.count('aborted')} | {outcomes.count('crashed')} | "
                    f"{outcomes.count('timeout')} | "
                    f"{sum(t.get('collisions', 0) for t in group)} | {outcomes.count('error')} |")
        lines.append("")
    return "\n".join(lines)
