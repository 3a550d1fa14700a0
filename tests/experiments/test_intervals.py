"""The summary's 95 % intervals: Wilson for the success rate, a bootstrap for the RMSE."""

import math

import numpy as np
import pytest

from swarmhive.experiments.metrics import (
    bootstrap_mean_rmse_ci,
    bootstrap_rmse_ci,
    condition_seed,
    summarise,
    wilson_interval,
)
from swarmhive.experiments.report import table_markdown

Z = 1.959964
Z2 = Z * Z  # 3.841458881...


# --- Wilson score interval, by hand -------------------------------------------------------
# centre = (p + z^2/2n) / (1 + z^2/n), half = z / (1 + z^2/n) * sqrt(p(1-p)/n + z^2/4n^2)

def test_wilson_all_successes_10_of_10():
    # p = 1: the half width is z^2/2n / (1 + z^2/n), so lo = 1 / (1 + z^2/n) = n / (n + z^2)
    # = 10 / 13.841459 = 0.722467, and hi = 1 exactly
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.722467, abs=1e-6)
    assert lo == pytest.approx(10 / (10 + Z2), rel=1e-12)
    assert hi == 1.0


def test_wilson_no_successes_0_of_10():
    # p = 0: lo = 0 exactly, hi = (z^2/n) / (1 + z^2/n) = z^2 / (n + z^2) = 0.277533
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0
    assert hi == pytest.approx(0.277533, abs=1e-6)


def test_wilson_half_5_of_10_is_symmetric_about_a_half():
    # p = 0.5: centre = 0.5; half = z / 1.3841459 * sqrt(0.025 + 0.0096036) = 0.263407,
    # so [0.236593, 0.763407]
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.236593, abs=1e-6)
    assert hi == pytest.approx(0.763407, abs=1e-6)
    assert lo + hi == pytest.approx(1.0, abs=1e-12)


def test_wilson_20_of_20_lower_bound_near_0_839():
    lo, hi = wilson_interval(20, 20)  # 20 / (20 + z^2) = 0.838875
    assert lo == pytest.approx(0.839, abs=5e-4) and hi == 1.0


def test_wilson_no_trials_is_uninformative_and_bad_counts_are_refused():
    assert wilson_interval(0, 0) == [0.0, 1.0]
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


# --- bootstrap of the RMSE -----------------------------------------------------------------

def _rmse_cm(errors_m) -> float:
    return math.sqrt(sum(e * e for e in errors_m) / len(errors_m)) * 100


def test_bootstrap_interval_contains_the_sample_rmse_in_cm():
    errors = [0.02, 0.05, 0.03, 0.08, 0.04, 0.06, 0.01, 0.07, 0.05, 0.03]
    lo, hi = bootstrap_rmse_ci(errors, seed=1)
    rmse = _rmse_cm(errors)  # squares in cm^2 sum to 238, sqrt(238 / 10) = 4.8785 cm
    assert rmse == pytest.approx(4.8785, abs=1e-4)
    assert lo < rmse < hi
    assert 1.0 <= lo and hi <= 8.0  # any resample's RMSE lies between the smallest and largest


def test_bootstrap_interval_shrinks_as_the_sample_grows():
    rng = np.random.default_rng(42)
    widths = []
    for n in (10, 100, 1000):
        errors = np.abs(rng.normal(0.0, 0.05, size=n))  # the same distribution each time
        lo, hi = bootstrap_rmse_ci(errors, seed=7)
        widths.append(hi - lo)
    assert widths[0] > widths[1] > widths[2] > 0
    assert widths[2] < widths[0] / 5  # about 1/sqrt(n): a factor 10 from 10 to 1000


def test_bootstrap_is_reproducible_for_a_seed_and_ignores_the_order_of_the_errors():
    errors = [0.02, 0.05, 0.03, 0.08, 0.04]
    first = bootstrap_rmse_ci(errors, seed=123)
    assert bootstrap_rmse_ci(errors, seed=123) == first  # bit for bit
    assert bootstrap_rmse_ci(errors[::-1], seed=123) == first
    assert bootstrap_rmse_ci(errors, seed=124) != first


def test_bootstrap_of_identical_errors_is_a_single_point():
    lo, hi = bootstrap_rmse_ci([0.04] * 7, seed=3)
    assert lo == hi
    assert lo == pytest.approx(4.0, rel=1e-12)


def test_bootstrap_needs_errors():
    with pytest.raises(ValueError):
        bootstrap_rmse_ci([], seed=0)


def test_mean_bootstrap_of_identical_errors_is_the_mean_of_the_drones():
    table = np.array([[0.02, 0.04], [0.02, 0.04], [0.02, 0.04]])
    lo, hi = bootstrap_mean_rmse_ci(table, seed=5)  # (2 + 4) / 2 cm in every resample
    assert lo == hi and lo == pytest.approx(3.0, rel=1e-12)


def test_mean_bootstrap_leaves_out_a_drone_missing_from_a_resample():
    # the follower landed in 2 of 3 trials: a resample of only the third trial (probability
    # (1/3)^3 = 3.7 %, above 2.5 %) has no follower RMSE and its mean is the leader's 2 cm,
    # as the mean row leaves out a drone with a null RMSE; every other resample gives 3 cm
    table = np.array([[0.02, 0.04], [0.02, 0.04], [0.02, np.nan]])
    lo, hi = bootstrap_mean_rmse_ci(table, seed=5)
    assert lo == pytest.approx(2.0, rel=1e-12) and hi == pytest.approx(3.0, rel=1e-12)
    with pytest.raises(ValueError):  # a trial without any landing error is not resampled
        bootstrap_mean_rmse_ci(np.array([[0.02, 0.04], [np.nan, np.nan]]), seed=5)


def test_condition_seed_is_stable_and_distinct_per_row():
    assert condition_seed("paper", 0.5, "leader") == condition_seed("paper", 0.5, "leader")
    assert condition_seed("paper", 0.5, "leader") == condition_seed("paper", 0.50, "leader")
    seeds = {condition_seed(m, v, d) for m in ("paper", "predictive") for v in (0.0, 0.5)
             for d in ("leader", "follower_2L", "mean")}
    assert len(seeds) == 12


# --- summarise on hand-made trial records -------------------------------------------------

def _trial(speed, outcome, errors, collisions=0, seed=0):
    names = ("leader", "follower_2L")
    return {"scenario": "paper", "method": "paper", "seed": seed,
            "platform_speed_mps": speed, "outcome": outcome, "collisions": collisions,
            "min_separation_m": 0.08,
            "drones": [{"name": n, "role": "leader" if n == "leader" else "follower",
                        "landed": e is not None, "landing_error_m": e}
                       for n, e in zip(names, errors, strict=True)] if errors else []}


def _trials():
    return [
        _trial(0.5, "landed", (0.03, 0.06), seed=1),  # the one success
        _trial(0.5, "landed", (0.04, 0.20), seed=2),  # follower beyond 15 cm
        _trial(0.5, "aborted", (0.05, None), seed=3),  # follower never landed
        {**_trial(0.5, "error", None, seed=4), "min_separation_m": None},  # raised
        _trial(1.0, "aborted", (None, None), seed=5),  # nobody landed
    ]


def _row(summary, speed, drone):
    return next(r for r in summary if r["platform_speed_mps"] == speed and r["drone"] == drone)


def test_summarise_hand_made_trials_rmse_success_and_intervals():
    summary = summarise(_trials())
    leader, follower, mean = (_row(summary, 0.5, d) for d in ("leader", "follower_2L", "mean"))
    # leader: 3, 4, 5 cm -> sqrt((9 + 16 + 25) / 3) = sqrt(50/3) = 4.0825 cm
    assert leader["rmse_cm"] == pytest.approx(math.sqrt(50 / 3), abs=1e-9)
    # follower: 6, 20 cm -> sqrt((36 + 400) / 2) = sqrt(218) = 14.7648 cm
    assert follower["rmse_cm"] == pytest.approx(math.sqrt(218), abs=1e-9)
    # mean row: the mean of the drones' RMSEs, (4.0825 + 14.7648) / 2 = 9.4237 cm
    assert mean["rmse_cm"] == pytest.approx((math.sqrt(50 / 3) + math.sqrt(218)) / 2, abs=1e-9)
    # 1 success of 4 trials (the raised one counts as a trial), every row of the condition
    # p = 0.25, n = 4: centre = (0.25 + z^2/8) / (1 + z^2/4) = 0.372472,
    # half = z / (1 + z^2/4) * sqrt(0.046875 + z^2/64) = 0.326886 -> [0.045587, 0.699358]
    for row in (leader, follower, mean):
        assert row["success_rate"] == 0.25 and row["trials"] == 4
        lo, hi = row["success_rate_ci95"]
        assert lo == pytest.approx(0.045587, abs=1e-6)
        assert hi == pytest.approx(0.699358, abs=1e-6)
    # bootstrap intervals: resamples of 3..5 cm lie within [3, 5]; of 6, 20 cm within [6, 20]
    lo, hi = leader["rmse_ci95_cm"]
    assert 3.0 <= lo < leader["rmse_cm"] < hi <= 5.0
    lo, hi = follower["rmse_ci95_cm"]
    assert 6.0 <= lo < follower["rmse_cm"] < hi <= 20.0
    # follower has two errors: a resample is (6, 6), (6, 20) or (20, 20), RMSE 6, 14.76 or 20,
    # with probabilities 1/4, 1/2, 1/4, so the 2.5th and 97.5th percentiles are 6 and 20
    assert follower["rmse_ci95_cm"] == pytest.approx([6.0, 20.0], abs=1e-9)
    lo, hi = mean["rmse_ci95_cm"]
    assert 3.0 <= lo < mean["rmse_cm"] < hi <= 20.0
    # a drone's interval is the bootstrap of its landing errors, seeded from its row's key
    assert leader["rmse_ci95_cm"] == bootstrap_rmse_ci(
        [0.03, 0.04, 0.05], condition_seed("paper", 0.5, "leader"))


def test_summarise_nobody_landed_has_null_rmse_intervals():
    summary = summarise(_trials())
    for drone in ("leader", "follower_2L", "mean"):
        row = _row(summary, 1.0, drone)
        assert row["rmse_cm"] is None and row["rmse_ci95_cm"] is None
        # 0 of 1: [0, z^2 / (1 + z^2)] = [0, 0.793451]
        assert row["success_rate_ci95"] == pytest.approx([0.0, 0.793451], abs=1e-6)


def test_summarise_is_the_same_whatever_the_order_of_trials_and_rows(validate):
    trials = _trials()
    forward = summarise(trials)
    backward = summarise(trials[::-1])
    assert forward == backward  # bit for bit, intervals included
    validate({"config": {}, "trials": [], "summary": forward}, "results")


def test_the_schema_refuses_a_malformed_interval(validate):
    import jsonschema

    row = summarise(_trials())[0]
    with pytest.raises(jsonschema.ValidationError):
        validate({"config": {}, "trials": [], "summary": [{**row, "rmse_ci95_cm": [1.0]}]},
                 "results")
    with pytest.raises(jsonschema.ValidationError):
        validate({"config": {}, "trials": [],
                  "summary": [{**row, "success_rate_ci95": [0.2, 1.5]}]}, "results")


# --- the table ------------------------------------------------------------------------------

def test_table_shows_the_interval_rows_from_the_mean_row():
    summary = summarise(_trials())
    table = table_markdown(summary, ["paper"], beside_paper=False)
    mean = _row(summary, 0.5, "mean")
    lo, hi = mean["rmse_ci95_cm"]
    assert "| success rate, Wilson 95 % | 25 % [5, 70] | 0 % [0, 79] |" in table
    assert (f"| mean RMSE, bootstrap 95 % (cm) | 9.42 [{lo:.1f}, {hi:.1f}] | n/a |"
            in table)
    # the rows that were there stay as they were
    assert "| success rate (landed, all within 15 cm) | 25 % | 0 % |" in table
    assert "| trials that raised | 1 | 0 |" in table


def test_table_of_a_summary_without_intervals_says_n_a():
    rows = [{"method": "paper", "platform_speed_mps": 0.0, "drone": d, "rmse_cm": 4.0,
             "success_rate": 1.0, "trials": 10, "collisions": 0, "min_separation_m": 0.05,
             "errors": 0} for d in ("leader", "mean")]
    table = table_markdown(rows, ["paper"])
    assert "| success rate, Wilson 95 % | n/a |" in table
    assert "| mean RMSE, bootstrap 95 % (cm) | n/a |" in table
