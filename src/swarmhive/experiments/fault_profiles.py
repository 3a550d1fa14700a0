"""Built-in fault profiles for `swarmhive campaign --faults PROFILE`, and the table per fault.

A profile turns a scenario and a trial's seed into the scenario that trial flies: each fault
alone (its times, durations and victims drawn from the seed), or `mixed`, a random combination
of one to three faults per trial. The draw is made inside the worker from the trial's seed, so
every trial has its own faults and a trial is reproducible from (scenario, method, seed,
profile) whatever the executor.

Faults are timed over the mission's busy part: the swarm takes off in about 1 s and tracks from
about 2-3 s, and at 0-1.5 m/s it is descending from about 4-8 s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmhive.config import Scenario, ScenarioError

Draw = Callable[[np.random.Generator, int, int], dict]  # (rng, n_drones, leader) -> overrides


def _follower(rng: np.random.Generator, n: int, leader: int) -> int:
    return int(rng.choice([i for i in range(n) if i != leader]))


def _window(rng, prefix: str, lo=2.0, hi=8.0, dur=(0.3, 2.0)) -> dict:
    return {f"faults.{prefix}_start_s": float(rng.uniform(lo, hi)),
            f"faults.{prefix}_duration_s": float(rng.uniform(*dur))}


FAULTS: dict[str, Draw] = {
    "occlusion": lambda r, n, k: _window(r, "tag_occlusion"),
    "occlusion_bursts": lambda r, n, k: {
        "faults.tag_occlusion_burst_prob": float(r.uniform(0.01, 0.05)),
        "faults.tag_occlusion_burst_frames": int(r.integers(3, 30))},
    "false_other_id": lambda r, n, k: {"faults.false_detection_prob": float(r.uniform(0.05, 0.3)),
                                       "faults.false_detection_kind": "other_id"},
    "false_mirrored": lambda r, n, k: {"faults.false_detection_prob": float(r.uniform(0.05, 0.3)),
                                       "faults.false_detection_kind": "mirrored"},
    "false_displaced": lambda r, n, k: {
        "faults.false_detection_prob": float(r.uniform(0.05, 0.3)),
        "faults.false_detection_kind": "displaced",
        "faults.false_detection_offset_m": float(r.uniform(0.2, 1.0))},
    "frame_drops": lambda r, n, k: {"faults.frame_drop_prob": float(r.uniform(0.1, 0.5))},
    "blur": lambda r, n, k: {**_window(r, "blur"), "faults.blur_px": float(r.uniform(6, 25))},
    "latency_spikes": lambda r, n, k: {"faults.latency_spike_prob": float(r.uniform(0.02, 0.2)),
                                       "faults.latency_spike_s": float(r.uniform(0.1, 0.5))},
    "mocap_dropouts": lambda r, n, k: {"faults.mocap_dropout_prob": float(r.uniform(0.05, 0.5))},
    "mocap_lost": lambda r, n, k: {**_window(r, "mocap_dropout", dur=(0.1, 3.0)),
                                   "faults.mocap_dropout_drone": int(r.integers(n))},
    "mocap_frozen": lambda r, n, k: {**_window(r, "mocap_freeze", dur=(0.2, 3.0)),
                                     "faults.mocap_freeze_drone": int(r.integers(n))},
    "mocap_swap": lambda r, n, k: {"faults.mocap_swap_at_s": float(r.uniform(2.0, 8.0)),
                                   "faults.mocap_swap_drones": [int(i) for i in r.choice(
                                       n, 2, replace=False)]},
    "leader_link_cut": lambda r, n, k: _window(r, "leader_link_cut"),
    "leader_link_delay": lambda r, n, k: {**_window(r, "leader_link_delay", dur=(0.5, 5.0)),
                                          "faults.leader_link_delay_s": float(r.uniform(0.05,
                                                                                        0.5))},
    "leader_link_reorder": lambda r, n, k: {
        "faults.leader_link_reorder_prob": float(r.uniform(0.1, 0.6)),
        "faults.leader_link_reorder_max_s": float(r.uniform(0.03, 0.2))},
    "follower_link_loss": lambda r, n, k: {
        **_window(r, "follower_link_loss", dur=(0.1, 0.9)),
        "faults.follower_link_loss_drone": _follower(r, n, k)},
    "follower_link_lost": lambda r, n, k: {
        **_window(r, "follower_link_loss", dur=(1.5, 60.0)),
        "faults.follower_link_loss_drone": _follower(r, n, k)},
    "gust": lambda r, n, k: {
        "faults.gust_at_touchdown_mps": [float(v) for v in r.normal(0.0, 1.0, 2)] + [0.0],
        "faults.gust_height_m": float(r.uniform(0.05, 0.4)),
        "faults.gust_duration_s": float(r.uniform(0.3, 2.0))},
    "weak_motor": lambda r, n, k: {"faults.weak_motor_factor": float(r.uniform(0.7, 0.95)),
                                   "faults.weak_motor_drone": _follower(r, n, k)},
    "robot_brake": lambda r, n, k: {"faults.robot_brake_at_s": float(r.uniform(3.0, 9.0))},
    "robot_turn": lambda r, n, k: {"faults.robot_turn_at_s": float(r.uniform(3.0, 9.0)),
                                   "faults.robot_turn_rate_rad_s": float(r.uniform(-0.6, 0.6))},
}

# Faults that set the same fields: `mixed` takes at most one of each group.
_GROUPS = [{"false_other_id", "false_mirrored", "false_displaced"},
           {"follower_link_loss", "follower_link_lost"}, {"occlusion", "occlusion_bursts"}]
MAX_MIXED = 3

PROFILES = ["none", *FAULTS, "mixed"]


def _mixed(rng: np.random.Generator) -> list[str]:
    names = list(FAULTS)
    chosen: list[str] = []
    for name in rng.permutation(names)[: int(rng.integers(1, MAX_MIXED + 1))]:
        group = next((g for g in _GROUPS if name in g), {name})
        if not group & set(chosen):
            chosen.append(str(name))
    return chosen


def check_profile(name: str) -> None:
    if name not in PROFILES:
        raise ScenarioError(f"--faults: unknown profile {name!r} (known: {', '.join(PROFILES)})")


def draw_faults(name: str, seed: int, n_drones: int, leader: int) -> tuple[list[str], dict]:
    """The faults of one trial: their names and the dotted overrides of `faults.*`."""
    check_profile(name)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 9]))
    kinds = [] if name == "none" else _mixed(rng) if name == "mixed" else [name]
    overrides: dict = {}
    for kind in kinds:
        overrides.update(FAULTS[kind](rng, n_drones, leader))
    return kinds, overrides


def apply_fault_profile(scenario: Scenario, name: str, seed: int = 0) -> Scenario:
    """The scenario with profile `name` drawn for the trial seeded `seed`."""
    _, overrides = draw_faults(name, seed, len(scenario.drones), scenario.leader_index)
    return scenario.with_overrides(**overrides) if overrides else scenario


# --- the table ---------------------------------------------------------------------------------

OUTCOMES = ["landed", "aborted", "crashed", "timeout", "error"]


def fault_rows(trials: list[dict]) -> list[dict]:
    """One row per fault type (a mixed trial counts under each of its faults) and a total."""
    groups: dict[str, list[dict]] = {}
    for trial in trials:
        for kind in trial.get("fault_kinds") or ["none"]:
            groups.setdefault(kind, []).append(trial)
    order = [k for k in PROFILES if k in groups]
    rows = [_row(kind, groups[kind]) for kind in order]
    rows.append(_row("all trials", trials))
    return rows


def _row(kind: str, trials: list[dict]) -> dict:
    errors = [d["landing_error_m"] for t in trials for d in t["drones"]
              if d["landed"] and d["landing_error_m"] is not None]
    return {
        "fault": kind, "trials": len(trials),
        "outcomes": {o: sum(t["outcome"] == o for t in trials) for o in OUTCOMES},
        "collisions": sum(int(t.get("collisions", 0)) for t in trials),
        "drones_left_flying": sum(int(t.get("drones_left_flying", 0)) for t in trials),
        "exceptions": sum(t.get("exception") is not None or t["outcome"] == "error"
                          for t in trials),
        "worst_landing_error_m": max(errors) if errors else None,
    }


def faults_markdown(trials: list[dict], profile: str) -> str:
    lines = [f"### Fault profile `{profile}`: {len(trials)} trials\n",
             "| fault | trials | " + " | ".join(OUTCOMES) + " | collisions | drones left flying"
             " | exceptions | worst landing error (cm) |",
             "|---|" + "---|" * (len(OUTCOMES) + 5)]
    for row in fault_rows(trials):
        worst = row["worst_landing_error_m"]
        cells = [row["fault"], str(row["trials"]), *(str(row["outcomes"][o]) for o in OUTCOMES),
                 str(row["collisions"]), str(row["drones_left_flying"]), str(row["exceptions"]),
                 "n/a" if worst is None else f"{100 * worst:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
