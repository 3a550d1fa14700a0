"""The success rule (metrics.trial_succeeded), by hand: landed, every drone within the paper's
15 cm, and no collision; each part alone fails a trial."""

from __future__ import annotations

from swarmhive.experiments.metrics import trial_succeeded


def _trial(errors, outcome="landed", collisions=0) -> dict:
    return {"outcome": outcome, "collisions": collisions,
            "drones": [{"name": f"d{i}", "landed": e is not None, "landing_error_m": e}
                       for i, e in enumerate(errors)]}


def test_landed_all_within_15_cm_and_no_collision_is_a_success():
    assert trial_succeeded(_trial([0.02, 0.149, 0.15]))  # 15 cm itself is within


def test_each_part_of_the_rule_alone_fails_the_trial():
    assert not trial_succeeded(_trial([0.02, 0.05, 0.1501]))  # one drone beyond 15 cm
    assert not trial_succeeded(_trial([0.02, 0.05, 0.06], collisions=1))  # a collision
    assert not trial_succeeded(_trial([0.02, 0.05, 0.06], outcome="aborted"))
    assert not trial_succeeded(_trial([0.02, 0.05, None]))  # a drone that did not land
