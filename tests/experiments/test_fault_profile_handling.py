"""Each fault profile flown with its fields pinned inside the mission's busy part (the paper
swarm, robot at 1 m/s, seed 4: tracking from 1.4 s, descending from about 7 s), checked for two
things: that the fault happened (what the ground station received, seen by a flight-loop sink,
or the trial record) and that what docs/faults.md says deals with it did (the phase, the
retirement or the gate's rejections). The pinned fields are the profile's own: the test fails
if the profile's draw sets other fields."""

from __future__ import annotations

import pytest

from swarmhive.config import load_scenario
from swarmhive.experiments.campaign import scenario_for_speed
from swarmhive.experiments.fault_profiles import FAULTS, draw_faults
from swarmhive.experiments.trial import run_trial

F = "faults."
PINNED = {
    "occlusion": {F + "tag_occlusion_start_s": 3.0, F + "tag_occlusion_duration_s": 1.5},
    "occlusion_bursts": {F + "tag_occlusion_burst_prob": 0.02,
                         F + "tag_occlusion_burst_frames": 10},
    "false_other_id": {F + "false_detection_prob": 0.3, F + "false_detection_kind": "other_id"},
    "false_mirrored": {F + "false_detection_prob": 0.3, F + "false_detection_kind": "mirrored"},
    "false_displaced": {F + "false_detection_prob": 0.3, F + "false_detection_kind": "displaced",
                        F + "false_detection_offset_m": 0.5},
    "frame_drops": {F + "frame_drop_prob": 0.4},
    "blur": {F + "blur_start_s": 3.0, F + "blur_duration_s": 2.0, F + "blur_px": 25.0},
    "latency_spikes": {F + "latency_spike_prob": 0.1, F + "latency_spike_s": 0.2},
    "mocap_dropouts": {F + "mocap_dropout_prob": 0.4},
    "mocap_lost": {F + "mocap_dropout_start_s": 3.0, F + "mocap_dropout_duration_s": 1.0,
                   F + "mocap_dropout_drone": 2},
    "mocap_frozen": {F + "mocap_freeze_start_s": 3.0, F + "mocap_freeze_duration_s": 2.0,
                     F + "mocap_freeze_drone": 1},
    "mocap_swap": {F + "mocap_swap_at_s": 3.0, F + "mocap_swap_drones": [0, 2]},
    "leader_link_cut": {F + "leader_link_cut_start_s": 3.0,
                        F + "leader_link_cut_duration_s": 1.5},
    "leader_link_delay": {F + "leader_link_delay_start_s": 3.0,
                          F + "leader_link_delay_duration_s": 3.0, F + "leader_link_delay_s": 0.4},
    "leader_link_reorder": {F + "leader_link_reorder_prob": 0.5,
                            F + "leader_link_reorder_max_s": 0.2},
    "follower_link_loss": {F + "follower_link_loss_start_s": 3.0,
                           F + "follower_link_loss_duration_s": 0.6,
                           F + "follower_link_loss_drone": 1},
    "follower_link_lost": {F + "follower_link_loss_start_s": 3.0,
                           F + "follower_link_loss_duration_s": 30.0,
                           F + "follower_link_loss_drone": 2},
    "gust": {F + "gust_at_touchdown_mps": [1.0, 1.0, 0.0], F + "gust_height_m": 0.3,
             F + "gust_duration_s": 1.0},
    "weak_motor": {F + "weak_motor_factor": 0.75, F + "weak_motor_drone": 1},
    "robot_brake": {F + "robot_brake_at_s": 4.0},
    "robot_turn": {F + "robot_turn_at_s": 4.0, F + "robot_turn_rate_rad_s": 0.5},
}
TAG_LOST_TIMEOUT_S = 1.0  # mission.tag_lost_timeout_s
MOCAP_STALE_S = 0.3  # health.mocap_stale_s
LINK_FAILSAFE_S = 1.0  # health.link_failsafe_s


class Received:
    """What reached the ground station: invalid mocap samples, silent links, detections of
    another id, the largest capture-to-arrival lag, detections arriving out of order."""

    def __init__(self):
        self.invalid = self.link_down = self.other_id = self.out_of_order = 0
        self.max_lag_s, self._newest = 0.0, -1.0

    def __call__(self, gs, obs, command) -> None:
        self.invalid += sum(int((~frame.valid).sum()) for frame in obs.mocap)
        self.link_down += int((~obs.link_ok).sum())
        for d in obs.detections:
            self.other_id += d.tag_id != gs.config.tag.tag_id
            self.max_lag_s = max(self.max_lag_s, d.t_arrival - d.t_capture)
            self.out_of_order += d.t_capture < self._newest
            self._newest = max(self._newest, d.t_capture)


@pytest.fixture(scope="module")
def base():
    scenario = scenario_for_speed(load_scenario(), 1.0)
    return scenario.with_overrides(**{"mission.time_limit_s": 15.0})


@pytest.fixture(scope="module")
def clean(base):
    return run_trial(base, "paper", 4)


def _phases(record) -> list[tuple[str, float, str]]:
    return [(p["phase"], p["t"], p["reason"]) for p in record["phases"]]


def _tag_lost_at(record) -> list[float]:
    return [t for phase, t, reason in _phases(record) if phase == "hold" and reason == "tag lost"]


def _landed_within_15_cm(record, except_drone=None) -> bool:
    return all(d["landed"] and d["landing_error_m"] < 0.15 for d in record["drones"]
               if d["name"] != except_drone)


def test_every_profile_has_a_pinned_case_with_the_fields_its_draw_sets():
    assert set(PINNED) == set(FAULTS)
    for name, fields in PINNED.items():
        for seed in range(5):
            assert set(draw_faults(name, seed, 3, 0)[1]) == set(fields), name


@pytest.mark.slow
@pytest.mark.parametrize("fault", sorted(PINNED))
def test_the_fault_happens_and_what_the_docs_name_handles_it(base, clean, fault):
    seen = Received()
    record = run_trial(base.with_overrides(**PINNED[fault]), "paper", 4, extra_sinks=[seen])
    assert record["exception"] is None and record["collisions"] == 0
    assert record["drones_left_flying"] == 0
    retired = {r["drone"]: r for r in record["retired"]}
    if fault in ("occlusion", "blur", "leader_link_cut"):
        # no fresh tag for 1 s: hold and climb, search again, found again, landed
        (lost,) = _tag_lost_at(record)
        assert lost == pytest.approx(3.0 + TAG_LOST_TIMEOUT_S, abs=0.1)
        assert [p for p, _, _ in _phases(record)][-2:] == ["descend", "landed"]
        assert record["outcome"] == "landed" and _landed_within_15_cm(record)
    elif fault == "occlusion_bursts":
        # bursts of 10 frames (1/3 s): fewer frames decoded than rendered than without; the
        # optical flow and the estimate's 1 s freshness bridge them, no hold needed
        assert record["frames_detected"] / record["frames_rendered"] < \
            clean["frames_detected"] / clean["frames_rendered"] - 0.05
        assert _tag_lost_at(record) == [] and record["outcome"] == "landed"
    elif fault == "false_other_id":
        # another tag's id: refused by id, before the plausibility gate
        assert seen.other_id > 10
        assert record["rejected_detections"] == seen.other_id
        assert record["platform_rejected"] == 0
        assert record["outcome"] == "landed" and _landed_within_15_cm(record)
    elif fault in ("false_mirrored", "false_displaced"):
        # the right id at an impossible pose: the tag plausibility gate
        assert record["platform_rejected"] > 10
        assert record["outcome"] == "landed" and _landed_within_15_cm(record)
    elif fault == "frame_drops":
        assert record["frames_rendered"] < 0.8 * clean["frames_rendered"]
        assert record["outcome"] == "landed"
    elif fault == "latency_spikes":
        assert seen.max_lag_s >= 0.2  # some detections 0.2 s later than the Pi's usual
        assert record["outcome"] == "landed"
    elif fault == "mocap_dropouts":
        # single missing samples: no drone unseen for 0.3 s, so nobody is retired
        assert seen.invalid > 100 and retired == {}
        assert record["outcome"] == "landed"
    elif fault == "mocap_lost":
        assert seen.invalid > 0
        assert retired["follower_3R"]["reason"] == "motion capture stale"
        assert retired["follower_3R"]["t"] == pytest.approx(3.0 + MOCAP_STALE_S, abs=0.05)
        assert record["outcome"] == "aborted"  # it was landed blind, off the pad
        assert _landed_within_15_cm(record, except_drone="follower_3R")
    elif fault == "mocap_frozen":
        assert retired["follower_2L"]["reason"] == "motion capture frozen"
        assert retired["follower_2L"]["t"] < 3.0 + 0.3  # within 10 repeated frames and a tick
        assert _landed_within_15_cm(record, except_drone="follower_2L")
    elif fault == "mocap_swap":
        # the first swapped frame is a jump for both; a retired leader aborts the mission
        assert {r["reason"] for r in retired.values()} == {"motion capture jump"}
        assert set(retired) == {"leader", "follower_3R"}
        assert all(r["t"] < 3.05 for r in retired.values())
        assert [p for p, _, _ in _phases(record)][-2:] == ["abort", "done"]
        assert record["outcome"] == "aborted"
    elif fault == "leader_link_delay":
        assert seen.max_lag_s >= 0.4  # late: applied at their capture time, the swarm lands
        assert record["outcome"] == "landed"
    elif fault == "leader_link_reorder":
        assert seen.out_of_order > 10
        assert record["outcome"] == "landed"
    elif fault == "follower_link_loss":
        # 0.6 s: under the 1 s failsafe, so the drone is not retired and lands on its slot
        assert seen.link_down > 0 and retired == {}
        assert record["outcome"] == "landed" and _landed_within_15_cm(record)
    elif fault == "follower_link_lost":
        # retired at 1 s; its stock firmware stops its motors in the air; the others land
        assert seen.link_down > 0
        assert retired["follower_3R"]["reason"] == "radio link lost"
        assert retired["follower_3R"]["t"] == pytest.approx(3.0 + LINK_FAILSAFE_S, abs=0.05)
        assert record["outcome"] == "crashed"
        assert _landed_within_15_cm(record, except_drone="follower_3R")
    else:  # gust, weak_motor, robot_brake, robot_turn: no event; the swarm still lands
        assert record["outcome"] == "landed" and _landed_within_15_cm(record)
        assert retired == {} and _tag_lost_at(record) == []
