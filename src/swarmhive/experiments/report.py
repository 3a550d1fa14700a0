"""The campaign report: results.json, table.md in the layout of the paper's Table I, figures."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarmhive.atomic_files import write_json_atomic
from swarmhive.experiments.class_tables import class_tables_markdown
from swarmhive.experiments.metrics import PAPER_TABLE_I, SAFE_LANDING_M, summarise


def _cell(row: dict | None, paper: float | None) -> str:
    ours = "n/a" if row is None or row["rmse_cm"] is None else f"{row['rmse_cm']:.2f}"
    return ours if paper is None else f"{ours} ({paper:.2f})"


def _success_ci_cell(row: dict) -> str:
    """`100 % [72, 100]`: the success rate and its Wilson 95 % interval, in percent."""
    ci = row.get("success_rate_ci95")
    if ci is None:
        return "n/a"
    return f"{100 * row['success_rate']:.0f} % [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"


def _rmse_ci_cell(row: dict) -> str:
    """`4.89 [4.1, 5.6]`: the mean row's RMSE and its bootstrap 95 % interval, in cm."""
    ci = row.get("rmse_ci95_cm")
    if row["rmse_cm"] is None or ci is None:
        return "n/a"
    return f"{row['rmse_cm']:.2f} [{ci[0]:.1f}, {ci[1]:.1f}]"


def table_markdown(summary: list[dict], methods: list[str], beside_paper: bool = True) -> str:
    """Table I per method: RMSE per drone and speed, with the paper's value in brackets for the
    paper's method when `beside_paper` (the paper's own experiment: its scenario); then the
    `mean` row's success rate, collisions, separation, failed trials, and the 95 % intervals
    of the success rate (Wilson) and of the mean RMSE (bootstrap), `n/a` for a results.json
    written before summaries carried them."""
    lines = []
    speeds = sorted({r["platform_speed_mps"] for r in summary})
    for method in methods:
        rows = [r for r in summary if r["method"] == method]
        drones = list(dict.fromkeys(r["drone"] for r in rows))
        compare = beside_paper and method == "paper"
        heading = "ours (paper)" if compare else "ours"
        lines.append(f"### Method `{method}`: landing RMSE in cm, {heading}\n")
        lines.append("| drone \\ robot speed (m/s) | " + " | ".join(f"{v:g}" for v in speeds)
                     + " |")
        lines.append("|---|" + "---|" * len(speeds))
        for drone in drones:
            cells = []
            for v in speeds:
                row = next((r for r in rows if r["drone"] == drone and
                            r["platform_speed_mps"] == v), None)
                paper = PAPER_TABLE_I.get(drone, {}).get(v) if compare else None
                cells.append(_cell(row, paper))
            lines.append(f"| {drone} | " + " | ".join(cells) + " |")
        columns: list[tuple[str, str, Callable[[Any], str]]] = [
            (f"success rate (landed, all within {SAFE_LANDING_M * 100:.0f} cm)",
             "success_rate", lambda x: f"{100 * x:.0f} %"),
            ("trials", "trials", str),
            ("collisions", "collisions", str),
            ("min separation (cm, clearance)", "min_separation_m",
             lambda x: "n/a" if x is None else f"{100 * x:.1f}"),
            ("trials that raised", "errors", str),
        ]
        for label, key, fmt in columns:
            cells = []
            for v in speeds:
                row = next((r for r in rows if r["drone"] == "mean" and
                            r["platform_speed_mps"] == v), None)
                cells.append("n/a" if row is None else fmt(row[key]))
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        intervals: list[tuple[str, Callable[[dict], str]]] = [
            ("success rate, Wilson 95 %", _success_ci_cell),
            ("mean RMSE, bootstrap 95 % (cm)", _rmse_ci_cell),
        ]
        for label, cell in intervals:
            cells = []
            for v in speeds:
                row = next((r for r in rows if r["drone"] == "mean" and
                            r["platform_speed_mps"] == v), None)
                cells.append("n/a" if row is None else cell(row))
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def write_report(document: dict, scenario, out_dir: Path) -> list[Path]:
    from swarmhive.experiments.plots import plot_campaign_trajectories, plot_rmse

    methods = document["config"]["methods"]
    trajectories = document.pop("_trajectories", {})
    write_json_atomic(out_dir / "results.json", document)
    table = table_markdown(document["summary"], methods,
                           beside_paper=document["config"]["scenario"] == "paper")
    table += class_tables_markdown(document["trials"], methods)
    (out_dir / "table.md").write_text(table)
    plot_rmse(document["summary"], out_dir / "rmse.png", methods)
    written = [out_dir / "results.json", out_dir / "table.md", out_dir / "rmse.png"]
    written += plot_campaign_trajectories(trajectories, scenario, out_dir)
    return written


def _read_results(folder: Path) -> dict:
    path = Path(folder) / "results.json"
    try:
        document = json.loads(path.read_text())
    except (OSError, ValueError):
        document = None
    if not (isinstance(document, dict) and isinstance(document.get("config"), dict)
            and isinstance(document.get("summary"), list)
            and isinstance(document.get("trials"), list)):
        raise ValueError(f"{path}: not a campaign's results.json")
    return document


def _command(config: dict) -> str:
    speeds = ",".join(f"{v:g}" for v in config["speeds"])
    lab = ""
    if config.get("backend") == "cflib":  # a lab campaign (experiments.lab_campaign)
        lab = (f" --backend cflib --crazyflies {config['crazyflies']} --mocap {config['mocap']}"
               + (f" --camera {config['camera']}" if config.get("camera") else ""))
    return (f"swarmhive campaign --scenario {config['scenario']} --speeds {speeds} "
            f"--methods {','.join(config['methods'])} --trials {config['trials']} "
            f"--seed {config['seed']}"
            + (f" --faults {config['faults']}" if config.get("faults") else "") + lab)


def results_markdown(folders: list[Path]) -> str:
    """The results tables of campaign folders (each holding a results.json), one section per
    folder with the command that reflies it: what `swarmhive report` prints and the results
    pages of the docs are made of. Raises ValueError naming a folder that holds no results."""
    sections = []
    for folder in folders:
        config, summary = (document := _read_results(folder))["config"], document["summary"]
        sections.append(f"## `{config['scenario']}`\n\n```\n{_command(config)}\n```\n\n"
                        + table_markdown(summary, config["methods"],
                                         beside_paper=config["scenario"] == "paper")
                        + class_tables_markdown(document["trials"], config["methods"]))
    return "\n".join(sections)


def pooled_markdown(folders: list[Path]) -> str:
    """One table over the trials of several campaigns of one scenario (e.g. the same campaign
    on several base seeds: `swarmhive report --pool`), with the command of each. Raises
    ValueError for folders of different scenarios or fault profiles, or a base seed given
    twice (its trials would count twice)."""
    documents = [_read_results(folder) for folder in folders]
    configs = [d["config"] for d in documents]
    for field in ("scenario", "faults"):
        if len({str(c.get(field)) for c in configs}) > 1:
            raise ValueError(f"--pool: the campaigns differ in {field} "
                             f"({', '.join(sorted({str(c.get(field)) for c in configs}))})")
    seeds = [c["seed"] for c in configs]
    if len(set(seeds)) < len(seeds):
        raise ValueError(f"--pool: base seed given twice ({seeds}): its trials would count twice")
    trials = [t for d in documents for t in d["trials"]]
    methods = list(dict.fromkeys(m for c in configs for m in c["methods"]))
    commands = "\n".join(_command(c) for c in configs)
    scenario = configs[0]["scenario"]
    return (f"## `{scenario}`, pooled over base seeds {', '.join(map(str, seeds))} "
            f"({len(trials)} trials)\n\n```\n{commands}\n```\n\n"
            + table_markdown(summarise(trials), methods, beside_paper=scenario == "paper")
            + class_tables_markdown(trials, methods))
