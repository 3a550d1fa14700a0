"""The figures checked by what they show, read back from the matplotlib objects before saving:
the trial's trajectories (a line per drone and the pad's path, labelled axes) and touchdowns
(each slot's 15 cm circle, each touchdown with its error), and the campaign's RMSE bars (a bar
per drone and speed at its RMSE, the paper's Table I values marked)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.patches import Circle

from swarmhive.config import load_scenario
from swarmhive.experiments.metrics import PAPER_TABLE_I
from swarmhive.experiments.plots import rmse_figure, trial_figure
from swarmhive.experiments.trial import TrialRecording

NAMES = ["leader", "follower_2L", "follower_3R"]
SLOTS = [(0.0, 0.0), (-0.2, 0.25), (-0.2, -0.25)]
TOUCHDOWNS = [(0.03, 0.04), (-0.1, 0.25), (-0.2, -0.12)]


def _recording() -> TrialRecording:
    recording = TrialRecording()
    for k in range(50):  # three drones converging on a pad that drives along x
        t = 0.1 * k
        pad = np.array([0.5 * t, 0.0, 0.7])
        start = np.array([[-3.0, 0.0, 0.0], [-3.0, 0.5, 0.0], [-3.0, -0.5, 0.0]])
        recording.t.append(t)
        recording.positions.append(start + (k / 49) * (pad + [0.0, 0.0, 0.1] - start))
        recording.platform.append(pad)
        recording.platform_yaw.append(0.0)
    return recording


def _record() -> dict:
    drones = [{"name": n, "role": "leader" if i == 0 else "follower", "landed": True,
               "slot_xy": list(SLOTS[i]), "touchdown_xy": list(TOUCHDOWNS[i]),
               "landing_error_m": float(np.hypot(*np.subtract(TOUCHDOWNS[i], SLOTS[i])))}
              for i, n in enumerate(NAMES)]
    return {"method": "paper", "platform_speed_mps": 0.5, "seed": 7, "outcome": "landed",
            "drones": drones}


@pytest.fixture
def trial_axes():
    recording = _recording()
    fig = trial_figure(recording, _record(), load_scenario())
    yield fig.axes, recording
    plt.close(fig)


def test_the_trajectory_panel_has_one_line_per_drone_on_its_path_and_the_pad_s(trial_axes):
    (ax3d, _), recording = trial_axes
    assert (ax3d.get_xlabel(), ax3d.get_ylabel(), ax3d.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    lines = {line.get_label(): line for line in ax3d.get_lines()}
    assert set(lines) == {*NAMES, "pad centre"}
    _, positions, platform, _ = recording.arrays()
    for i, name in enumerate(NAMES):
        xs, ys, zs = lines[name].get_data_3d()
        assert np.allclose(np.column_stack([xs, ys, zs]), positions[:, i])
    xs, ys, zs = lines["pad centre"].get_data_3d()
    assert np.allclose(np.column_stack([xs, ys, zs]), platform)
    assert "paper" in ax3d.get_title() and "landed" in ax3d.get_title()


def test_the_touchdown_panel_draws_each_slot_s_15_cm_circle_and_each_error(trial_axes):
    (_, top), _ = trial_axes
    circles = [p for p in top.patches if isinstance(p, Circle) and not p.get_fill()]
    assert sorted((round(c.center[0], 6), round(c.center[1], 6)) for c in circles) == \
        sorted(SLOTS)
    assert all(c.get_radius() == pytest.approx(0.15) for c in circles)
    labels = top.get_legend_handles_labels()[1]
    record = _record()
    assert labels == [f"{d['name']}: {100 * d['landing_error_m']:.1f} cm" for d in record["drones"]]
    points = np.concatenate([c.get_offsets() for c in top.collections
                             if isinstance(c, PathCollection)])
    for touchdown in TOUCHDOWNS:
        assert np.any(np.all(np.isclose(points, touchdown), axis=1))


def _summary(methods) -> list[dict]:
    rows = []
    for m, method in enumerate(methods):
        for d, drone in enumerate(NAMES):
            for speed in (0.0, 0.5, 1.0, 1.5):
                rows.append({"method": method, "drone": drone, "platform_speed_mps": speed,
                             "rmse_cm": 3.0 + d + 2 * speed + 10 * m})
        rows.append({"method": method, "drone": "mean", "platform_speed_mps": 0.0,
                     "rmse_cm": 99.0})
    return rows


def test_the_rmse_figure_has_a_bar_per_drone_and_speed_and_marks_the_paper_s_values():
    methods = ["paper", "predictive"]
    summary = _summary(methods)
    fig = rmse_figure(summary, methods)
    try:
        assert len(fig.axes) == len(methods)
        for m, (ax, method) in enumerate(zip(fig.axes, methods, strict=True)):
            assert ax.get_xlabel() == "robot speed (m/s)"
            assert ax.get_ylabel() == "landing RMSE (cm)"
            assert method in ax.get_title()
            assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "0.5", "1", "1.5"]
            bars = {c.get_label(): c for c in ax.containers}
            assert list(bars) == NAMES  # one bar group per drone, the mean row left out
            for d, drone in enumerate(NAMES):
                heights = [bar.get_height() for bar in bars[drone]]
                assert heights == pytest.approx([3.0 + d + 2 * v + 10 * m
                                                 for v in (0.0, 0.5, 1.0, 1.5)])
            marks = [c for c in ax.collections if isinstance(c, PathCollection)]
            assert len(marks) == len(NAMES)  # the paper's value over each drone's bars
            for drone, mark in zip(NAMES, marks, strict=True):
                centres = [bar.get_x() + bar.get_width() / 2 for bar in bars[drone]]
                offsets = mark.get_offsets()
                assert np.allclose(offsets[:, 0], centres)
                assert np.allclose(offsets[:, 1], [PAPER_TABLE_I[drone][v]
                                                   for v in (0.0, 0.5, 1.0, 1.5)])
            assert "paper" in ax.get_legend_handles_labels()[1]
    finally:
        plt.close(fig)
