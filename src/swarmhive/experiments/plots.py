"""Figures: a trial's 3-D trajectories with its touchdown points, and a campaign's RMSE bars."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarmhive.experiments.metrics import PAPER_TABLE_I  # noqa: E402

DRONE_COLOURS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown",
                 "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]


def _colour(i: int) -> str:
    return DRONE_COLOURS[i % len(DRONE_COLOURS)]


def plot_trajectories(ax, t, positions, platform, names, pad_height_m: float) -> None:
    """3-D paths of every drone (positions (T,N,3)) and of the pad centre (platform (T,3))."""
    for i, name in enumerate(names):
        ax.plot(positions[:, i, 0], positions[:, i, 1], positions[:, i, 2], color=_colour(i),
                lw=1.2, label=name)
        ax.scatter(*positions[-1, i], color=_colour(i), s=12)
    ax.plot(platform[:, 0], platform[:, 1], platform[:, 2], color="black", lw=2.0, ls="--",
            label="pad centre")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_zlim(0, max(1.6, float(np.nanmax(positions[:, :, 2])) + 0.1))
    _equal_xy(ax, positions, platform)


def _equal_xy(ax, positions, platform) -> None:
    xy = np.concatenate([positions[:, :, :2].reshape(-1, 2), platform[:, :2]])
    lo, hi = np.nanmin(xy, axis=0), np.nanmax(xy, axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.5) + 0.2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)


def plot_touchdowns(ax, record: dict, pad_radius_m: float) -> None:
    """Top view of the pad (platform frame): slots and touchdown points, errors in cm."""
    ax.add_patch(plt.Circle((0, 0), pad_radius_m, color="0.85", zorder=0))
    for i, drone in enumerate(record["drones"]):
        slot = drone["slot_xy"]
        ax.scatter(*slot, marker="+", s=120, color=_colour(i), zorder=2)
        ax.add_patch(plt.Circle(slot, 0.15, fill=False, ls=":", color=_colour(i)))
        if drone["touchdown_xy"] is not None:
            ax.scatter(*drone["touchdown_xy"], color=_colour(i), s=30, zorder=3,
                       label=f"{drone['name']}: {100 * drone['landing_error_m']:.1f} cm")
    ax.set_aspect("equal")
    lim = pad_radius_m + 0.1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("platform x (m, forward)")
    ax.set_ylabel("platform y (m, left)")
    ax.set_title("touchdown on the pad (+ slot, 15 cm circle)")
    if any(drone["touchdown_xy"] is not None for drone in record["drones"]):
        ax.legend(fontsize=7, loc="lower left")  # no touchdown: no legend (and no warning)


def plot_trial(recording, record: dict, scenario, out_path: Path) -> None:
    _save(trial_figure(recording, record, scenario), out_path)


def _save(fig, out_path: Path) -> None:
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def trial_figure(recording, record: dict, scenario):
    """The trial's figure, unsaved: 3-D trajectories (left), touchdowns on the pad (right)."""
    t, positions, platform, _ = recording.arrays()
    fig = plt.figure(figsize=(12, 5.5))
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    names = [d["name"] for d in record["drones"]]
    plot_trajectories(ax3d, t, positions, platform, names, scenario.pad.height_m)
    ax3d.set_title(f"{record['method']} at {record['platform_speed_mps']} m/s, seed "
                   f"{record['seed']}: {record['outcome']}")
    ax3d.legend(fontsize=7, loc="upper left")
    plot_touchdowns(fig.add_subplot(1, 2, 2), record, scenario.pad.radius_m)
    fig.tight_layout()
    return fig


def plot_rmse(summary: list[dict], out_path: Path, methods: list[str]) -> None:
    _save(rmse_figure(summary, methods), out_path)


def rmse_figure(summary: list[dict], methods: list[str]):
    """Bars of RMSE per drone and speed (paper Figure 7), the paper's values marked; unsaved."""
    rows = [r for r in summary if r["drone"] != "mean"]
    drones = list(dict.fromkeys(r["drone"] for r in rows))
    speeds = sorted({r["platform_speed_mps"] for r in rows})
    fig, axes = plt.subplots(1, len(methods), figsize=(5.5 * len(methods), 4.2), squeeze=False)
    width = 0.8 / max(len(drones), 1)
    for ax, method in zip(axes[0], methods, strict=True):
        for k, drone in enumerate(drones):
            values = [next((r["rmse_cm"] for r in rows if r["method"] == method and r["drone"]
                            == drone and r["platform_speed_mps"] == v), None) for v in speeds]
            x = np.arange(len(speeds)) + (k - (len(drones) - 1) / 2) * width
            ax.bar(x, [np.nan if v is None else v for v in values], width, color=_colour(k),
                   label=drone)
            paper = PAPER_TABLE_I.get(drone)
            if paper is not None:
                marks = [paper.get(v, np.nan) for v in speeds]
                ax.scatter(x, marks, marker="_", s=300, color="black", zorder=3,
                           label="paper" if k == 0 else None)
        ax.set_xticks(np.arange(len(speeds)), [f"{v:g}" for v in speeds])
        ax.set_xlabel("robot speed (m/s)")
        ax.set_ylabel("landing RMSE (cm)")
        ax.set_title(f"method: {method}")
        ax.legend(fontsize=7)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_campaign_trajectories(trajectories: dict, scenario, out_dir: Path) -> list[Path]:
    """One figure per speed: the recorded trial of each method, side by side."""
    by_speed: dict[float, list] = {}
    for (method, speed, seed), trajectory in trajectories.items():
        by_speed.setdefault(speed, []).append((method, seed, trajectory))
    names = [d.name for d in scenario.drones]
    written = []
    for speed, entries in sorted(by_speed.items()):
        fig = plt.figure(figsize=(6 * len(entries), 5.5))
        for k, (method, seed, traj) in enumerate(sorted(entries)):
            ax = fig.add_subplot(1, len(entries), k + 1, projection="3d")
            plot_trajectories(ax, np.array(traj["t"]), np.array(traj["positions"]),
                              np.array(traj["platform"]), names, scenario.pad.height_m)
            ax.set_title(f"{method}, robot at {speed:g} m/s (seed {seed})")
            ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        path = out_dir / f"trajectories_{speed:g}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
