"""The campaign report: results.json, table.md in the layout of the paper's Table I, figures."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarmhive.atomic_files import write_json_atomic
from swarmhive.experiments.metrics import PAPER_TABLE_I, SAFE_LANDING_M


def _cell(row: dict | None, paper: float | None) -> str:
    ours = "n/a" if row is None or row["rmse_cm"] is None else f"{row['rmse_cm']:.2f}"
    return ours if paper is None else f"{ours} ({paper:.2f})"


def table_markdown(summary: list[dict], methods: list[str]) -> str:
    """Table I per method: RMSE per drone and speed with the paper's value in brackets."""
    lines = []
    speeds = sorted({r["platform_speed_mps"] for r in summary})
    for method in methods:
        rows = [r for r in summary if r["method"] == method]
        drones = list(dict.fromkeys(r["drone"] for r in rows))
        lines.append(f"### Method `{method}`: landing RMSE in cm, ours (paper)\n")
        lines.append("| drone \\ robot speed (m/s) | " + " | ".join(f"{v:g}" for v in speeds)
                     + " |")
        lines.append("|---|" + "---|" * len(speeds))
        for drone in drones:
            cells = []
            for v in speeds:
                row = next((r for r in rows if r["drone"] == drone and
                            r["platform_speed_mps"] == v), None)
                paper = PAPER_TABLE_I.get(drone, {}).get(v) if method == "paper" else None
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
        lines.append("")
    return "\n".join(lines)


def write_report(document: dict, scenario, out_dir: Path) -> list[Path]:
    from swarmhive.experiments.plots import plot_campaign_trajectories, plot_rmse

    methods = document["config"]["methods"]
    trajectories = document.pop("_trajectories", {})
    write_json_atomic(out_dir / "results.json", document)
    table = table_markdown(document["summary"], methods)
    (out_dir / "table.md").write_text(table)
    plot_rmse(document["summary"], out_dir / "rmse.png", methods)
    written = [out_dir / "results.json", out_dir / "table.md", out_dir / "rmse.png"]
    written += plot_campaign_trajectories(trajectories, scenario, out_dir)
    return written
