"""Every fault ends in a defined outcome: no exception, no drone left flying, no collision.

Each fault profile flies one seeded trial (its times, durations and victims drawn from the seed,
as `swarmhive campaign --faults` does) on the paper swarm with the robot at 1 m/s. The mission's
time limit is cut to 25 s so that a fault which makes the swarm give up does so quickly.
"""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.experiments.campaign import scenario_for_speed
from swarmhive.experiments.fault_profiles import (
    FAULTS,
    apply_fault_profile,
    draw_faults,
    fault_rows,
    faults_markdown,
)
from swarmhive.experiments.trial import run_trial

DEFINED = {"landed", "aborted", "crashed"}  # crashed: a drone tipped off the pad (no collision)


@pytest.fixture(scope="module")
def base():
    scenario = scenario_for_speed(load_scenario(), 1.0)
    return scenario.with_overrides(**{"mission.time_limit_s": 25.0})


def _fly(scenario, seed=4):
    record = run_trial(scenario, "paper", seed)
    assert record["exception"] is None, record["exception"]
    assert record["drones_left_flying"] == 0
    assert record["collisions"] == 0
    assert record["outcome"] in DEFINED
    return record


@pytest.mark.slow
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_each_fault_profile_ends_in_a_defined_outcome(base, fault):
    _fly(apply_fault_profile(base, fault, seed=4))


def test_leader_mocap_lost_aborts_to_a_safe_landing_away_from_the_robot(base):
    record = _fly(base.with_overrides(**{"faults.mocap_dropout_drone": 0,
                                         "faults.mocap_dropout_start_s": 3.0,
                                         "faults.mocap_dropout_duration_s": 2.0}))
    assert record["outcome"] == "aborted"
    assert record["retired"][0]["drone"] == "leader"
    assert record["retired"][0]["reason"] == "motion capture stale"
    # Retired 0.3 s (MOCAP_STALE_S) after the last pose, within one control tick.
    assert record["retired"][0]["t"] == pytest.approx(3.0 + 0.3, abs=0.04)
    assert [p["phase"] for p in record["phases"]][-2:] == ["abort", "done"]
    assert not any(d["landed"] for d in record["drones"])  # nobody on the pad: all on the floor


def test_swapped_rigid_bodies_are_caught_by_the_plausibility_gate(base):
    record = _fly(base.with_overrides(**{"faults.mocap_swap_at_s": 3.0,
                                         "faults.mocap_swap_drones": [1, 2]}))
    assert {r["drone"] for r in record["retired"]} == {"follower_2L", "follower_3R"}
    assert all(r["reason"] == "motion capture jump" for r in record["retired"])
    assert all(r["t"] < 3.05 for r in record["retired"])  # the first swapped frame
    leader = record["drones"][0]
    assert leader["landed"] and leader["landing_error_m"] < 0.15
    assert record["outcome"] == "aborted"  # the followers landed blind, on the floor


def test_frozen_pose_is_detected_and_the_drone_landed_blind(base):
    record = _fly(base.with_overrides(**{"faults.mocap_freeze_drone": 2,
                                         "faults.mocap_freeze_start_s": 3.0,
                                         "faults.mocap_freeze_duration_s": 5.0}))
    (retired,) = record["retired"]
    assert retired["drone"] == "follower_3R" and retired["reason"] == "motion capture frozen"
    assert record["mocap_rejected"] > 0


def test_follower_link_lost_for_good_is_landed_by_its_failsafe(base):
    record = _fly(base.with_overrides(**{"faults.follower_link_loss_drone": 1,
                                         "faults.follower_link_loss_start_s": 3.0,
                                         "faults.follower_link_loss_duration_s": 100.0}))
    (retired,) = record["retired"]
    assert retired["reason"] == "radio link lost"
    assert retired["t"] == pytest.approx(4.0, abs=0.04)  # LINK_FAILSAFE_S = 1 s
    others = [d for d in record["drones"] if d["name"] != retired["drone"]]
    assert all(d["landed"] and d["landing_error_m"] < 0.15 for d in others)


def test_false_mirrored_detections_are_rejected_and_the_swarm_lands(base):
    record = _fly(base.with_overrides(**{"faults.false_detection_prob": 0.3,
                                         "faults.false_detection_kind": "mirrored"}))
    assert record["platform_rejected"] > 10
    assert record["outcome"] == "landed"
    assert max(d["landing_error_m"] for d in record["drones"]) < 0.15


def test_mixed_draws_differ_by_seed_and_repeat_for_the_same_seed():
    draws = [draw_faults("mixed", seed, 3, 0) for seed in range(40)]
    assert draws[7] == draw_faults("mixed", 7, 3, 0)
    kinds = {k for names, _ in draws for k in names}
    assert len(kinds) >= 15
    assert all(1 <= len(names) <= 3 for names, _ in draws)
    assert len({tuple(names) for names, _ in draws}) > 20


def test_fault_table_counts_each_fault_of_a_mixed_trial():
    drone = {"name": "leader", "role": "leader", "landed": True, "slot_xy": [0, 0],
             "touchdown_xy": [0, 0], "landing_error_m": 0.08}
    trials = [{"outcome": "landed", "drones": [drone], "collisions": 0, "drones_left_flying": 0,
               "exception": None, "fault_kinds": ["blur", "gust"]},
              {"outcome": "aborted", "drones": [{**drone, "landed": False,
                                                 "landing_error_m": None}],
               "collisions": 0, "drones_left_flying": 0, "exception": None,
               "fault_kinds": ["gust"]}]
    rows = {r["fault"]: r for r in fault_rows(trials)}
    assert rows["gust"]["trials"] == 2 and rows["blur"]["trials"] == 1
    assert rows["gust"]["outcomes"]["aborted"] == 1
    assert rows["all trials"]["worst_landing_error_m"] == pytest.approx(0.08)
    assert "| gust | 2 | 1 | 1 | 0 | 0 | 0 | 0 | 0 | 0 | 8.0 |" in faults_markdown(trials, "mixed")
    assert np.isfinite(rows["blur"]["worst_landing_error_m"])


def test_blind_landing_moves_out_of_the_robot_disc_then_descends_and_cuts():
    from swarmhive.config import HealthSpec
    from swarmhive.mission.health import SwarmHealth
    from swarmhive.mission.interface import Mode, SwarmCommand

    spec = HealthSpec()
    blind_descent_mps, blind_move_mps = spec.blind_descent_mps, spec.blind_move_mps
    health = SwarmHealth(3, spec, keep_out_m=0.9)
    positions = np.array([[-0.3, 0.0, 1.0], [-0.3, 0.28, 1.0], [-3.0, -0.28, 1.0]])
    last_seen = np.array([1.0, 0.5, 0.5])  # drones 1 and 2 unseen for 0.5 s
    newly = health.update(1.0, last_seen, positions, None, np.ones(3, bool),
                          platform_xy=np.zeros(2))
    assert newly == [1, 2]
    spot = health.retirements[1].spot
    assert np.hypot(*spot) == pytest.approx(0.9)  # pushed radially to the keep-out circle
    assert np.allclose(health.retirements[2].spot, positions[2, :2])  # already clear: in place
    hover = SwarmCommand.hold(0.0, np.full(3, Mode.FULL_STATE), positions, np.zeros(3))
    move_s = float(np.hypot(*(spot - positions[1, :2]))) / blind_move_mps
    for t, z_drop in ((1.0 + move_s, 0.0), (1.0 + move_s + 1.0, blind_descent_mps)):
        command = health.override(SwarmCommand(t, hover.modes, hover.positions, hover.velocities,
                                               hover.accelerations, hover.yaws), np.zeros(3))
        assert np.allclose(command.positions[1, :2], spot, atol=1e-9)
        assert command.positions[1, 2] == pytest.approx(1.0 - z_drop)
        assert command.modes[1] == Mode.FULL_STATE
    late = health.override(SwarmCommand(20.0, hover.modes, hover.positions, hover.velocities,
                                        hover.accelerations, hover.yaws), np.zeros(3))
    assert list(late.modes) == [Mode.FULL_STATE, Mode.CUT, Mode.CUT]
    assert health.all_down(20.0, np.zeros(3), positions)
    health.update(20.0, np.full(3, 20.0), positions, np.array([False, True, True]),
                  np.array([True, False, False]))
    # the leader cannot hear its commands yet
    assert not health.all_down(20.0, np.zeros(3), positions)


def test_follower_radio_loss_in_a_tight_formation_touches_no_neighbour():
    """Slots 0.24 m apart (5 cm between bodies), robot at 0.5 m/s, follower_3R deaf for 0.78 s
    while the swarm closes on the pad (the profile's draw for seed 1007). On its stale full-state
    setpoint it ran on along the feed-forward into the leader (contact at 4.87 s); its watchdog
    now holds it at its last setpoint at rest, and it rejoins and lands when the link returns."""
    scenario = scenario_for_speed(load_scenario(), 0.5).with_overrides(
        **{"pad.slot_spacing_m": 0.24})
    kinds, overrides = draw_faults("follower_link_loss", 1007, 3, 0)
    assert overrides["faults.follower_link_loss_drone"] == 2
    record = _fly(apply_fault_profile(scenario, "follower_link_loss", seed=1007), seed=1007)
    assert record["collisions"] == 0 and record["min_separation_m"] > 0.0
    assert record["outcome"] == "landed" and record["retired"] == []
    assert all(d["landed"] for d in record["drones"])
