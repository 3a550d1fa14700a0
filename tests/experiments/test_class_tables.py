"""Results by class of the drawn world, checked against a hand count."""

import math

from swarmhive.experiments.class_tables import class_tables_markdown


def _trial(method, path, start, errors_m, outcome="landed", stops=False):
    names = ("leader", "follower_2L", "follower_3R")
    return {"method": method, "outcome": outcome, "collisions": 0, "drawn": {},
            "classes": {"path_kind": path, "path": path, "start": start,
                        "stops_for_good": stops},
            "drones": [{"name": n, "landing_error_m": e} for n, e in zip(names, errors_m,
                                                                         strict=True)]}


def _row(text: str, first: str, method: str) -> list[str]:
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:2] == [first, method]:
            return cells
    raise AssertionError(f"no row {first} / {method} in\n{text}")


def test_each_class_counts_its_trials_success_and_rmse_by_hand():
    trials = [
        _trial("paper", "line", "behind", [0.03, 0.04, 0.05]),
        _trial("paper", "line", "beside", [0.03, 0.20, 0.05]),  # one drone 20 cm off: fails
        _trial("paper", "curve", "beside", [None, None, None], outcome="aborted"),
        _trial("predictive", "curve", "beside", [0.02, 0.02, 0.02], stops=True),
    ]
    text = class_tables_markdown(trials, ["paper", "predictive"])
    line = _row(text, "line", "paper")
    assert line[2] == "2" and line[3].startswith("50 % [")
    rmse = 100 * math.sqrt((0.03**2 + 0.04**2 + 0.05**2 + 0.03**2 + 0.20**2 + 0.05**2) / 6)
    assert line[4].startswith(f"{rmse:.2f} [")
    curve = _row(text, "curve", "paper")
    assert curve[2:5] == ["1", "0 % [0, 79]", "n/a"] and curve[5] == "1"  # aborted
    beside = _row(text, "beside", "paper")
    assert beside[2] == "2" and beside[3].startswith("0 % [") and beside[5] == "1"
    assert _row(text, "true", "predictive")[3].startswith("100 % [")
    assert _row(text, "behind", "paper")[4] == "4.08 [4.1, 4.1]"  # sqrt((9 + 16 + 25) / 3) cm


def test_a_campaign_on_a_fixed_world_has_no_class_tables():
    trial = _trial("paper", "line", "behind", [0.03, 0.04, 0.05])
    del trial["drawn"]
    assert class_tables_markdown([trial], ["paper"]) == ""
