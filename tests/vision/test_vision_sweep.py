import csv

from swarmhive.experiments.vision_sweep import COLUMNS, run_vision_sweep


def test_quick_sweep_writes_the_datasheet_and_shows_range_limits(tmp_path):
    rows = run_vision_sweep(tmp_path, quick=True, seed=1)
    for name in ("sweep.csv", "sweep.md", "sweep.png"):
        assert (tmp_path / name).stat().st_size > 0
    with (tmp_path / "sweep.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == len(rows) and tuple(table[0]) == COLUMNS

    def rate(range_m, angle, blur=0.0):
        (row,) = [r for r in rows if (r["range_m"], r["azimuth_deg"], r["blur_px"])
                  == (range_m, angle, blur)]
        return row["detection_rate"]

    assert rate(1.5, 0.0) == 1.0 and rate(3.0, 45.0) >= 2 / 3
    assert rate(6.0, 70.0) == 0.0 and rate(3.0, 70.0) < 1.0  # edge-on shortens the range
    assert rate(1.5, 0.0, 8.0) == 1.0 and rate(4.5, 0.0, 8.0) == 0.0  # blur shortens it
    near = [r for r in rows if r["range_m"] == 1.5 and r["blur_px"] == 0]
    assert all(r["position_error_median_m"] < 0.01 for r in near)

    def error_m(range_m):
        (row,) = [r for r in rows if (r["range_m"], r["azimuth_deg"], r["blur_px"])
                  == (range_m, 0.0, 0.0)]
        return row["position_error_median_m"]

    # docs/simulation.md's datasheet (20 frames a condition): 0.05 cm at 1 m, 0.45 cm at 2 m,
    # 0.7 cm at 3 m; the quick sweep's 3 frames get a margin (measured 0.001, 0.33, 0.56 cm)
    assert error_m(0.3) < 0.001 and error_m(1.5) < 0.006 and error_m(3.0) < 0.012
