"""The fault kinds tests/sim/test_faults.py leaves out, each checked where it enters: frame drops
and latency spikes at the leader's Pi, whole-frame occlusion, per-frame mocap dropouts, and the
default victim. Unit checks on the injector, then the same faults in SimBackend with the leader
hovering 1.8 m behind the static pad, the tag in view (it detects from about 0.6 s on)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import FaultSpec, load_scenario
from swarmhive.mission.interface import MocapFrame, Mode, SwarmCommand
from swarmhive.sim.backend import SimBackend
from swarmhive.sim.faults import OCCLUDER_GREY, FaultInjector, victim

HOVER_START = np.array([[-1.3, 0.0, 0.0], [-3.0, 1.0, 0.0], [-3.0, -1.0, 0.0]])  # m
HOVER_Z_M = 1.1  # the pad at 0.70 m, the tag 0.48 m ahead of its centre: in the camera's view


def _injector(**fields) -> FaultInjector:
    return FaultInjector(FaultSpec(**fields), np.random.default_rng(3), n_drones=3, leader=0)


def _binomial_band(p: float, n: int) -> tuple[float, float]:
    """A 5-sigma band on the observed rate of n Bernoulli(p) draws."""
    half = 5 * np.sqrt(p * (1 - p) / n)
    return p - half, p + half


def hover(fields: dict | None = None, until_s: float = 3.0):
    """The leader hovering in view of the tag until `until_s`; the backend and every detection
    that reached the ground station (the followers rest on the floor)."""
    scenario = load_scenario()
    if fields:
        scenario = scenario.with_overrides(**fields)
    backend = SimBackend(scenario, 0, HOVER_START, np.zeros(3))
    target = HOVER_START.copy()
    target[0, 2] = HOVER_Z_M
    modes = np.array([Mode.FULL_STATE, Mode.IDLE, Mode.IDLE])
    t, detections = 0.0, []
    while t < until_s:
        t = round(t + 0.02, 6)
        detections += backend.advance(t).detections
        backend.send(SwarmCommand(t, modes, target, np.zeros((3, 3)), np.zeros((3, 3)),
                                  np.zeros(3)))
    return backend, detections


@pytest.fixture(scope="module")
def clean():
    return hover()


# --- the injector alone --------------------------------------------------------------------------


def test_frame_drops_hit_frames_at_the_configured_rate_and_none_when_off():
    n = 20_000
    injector = _injector(frame_drop_prob=0.3)
    drops = np.array([injector.drop_frame(k / 30) for k in range(n)])
    lo, hi = _binomial_band(0.3, n)
    assert lo < drops.mean() < hi
    off = _injector()
    assert not any(off.drop_frame(k / 30) for k in range(1000))


def test_latency_spikes_add_their_duration_at_the_configured_rate():
    n = 20_000
    injector = _injector(latency_spike_prob=0.1, latency_spike_s=0.35)
    extra = np.array([injector.latency_spike() for _ in range(n)])
    assert set(np.unique(extra)) == {0.0, 0.35}
    lo, hi = _binomial_band(0.1, n)
    assert lo < (extra > 0).mean() < hi
    assert _injector().latency_spike() == 0.0


def test_whole_frame_occlusion_greys_the_whole_frame_inside_its_window_only():
    injector = _injector(tag_occlusion_start_s=1.0, tag_occlusion_duration_s=0.5,
                         whole_frame_occlusion=True)
    image = np.random.default_rng(0).integers(0, 256, (480, 640), dtype=np.uint8)
    corners = np.array([[300.0, 200.0], [340.0, 200.0], [340.0, 240.0], [300.0, 240.0]])
    for t in (0.99, 1.5):  # a window is [start, start + duration)
        assert np.array_equal(injector.corrupt_frame(t, image, lambda: corners), image)
    for tag_pixels in (lambda: corners, lambda: None):  # the tag in view or not
        during = injector.corrupt_frame(1.0, image, tag_pixels)
        assert np.all(during == OCCLUDER_GREY)
    assert np.array_equal(image, np.random.default_rng(0).integers(0, 256, (480, 640),
                                                                   dtype=np.uint8))  # a copy


def test_per_frame_mocap_dropouts_mark_each_drone_invalid_independently_at_the_rate():
    p, n_frames = 0.3, 4000
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.0, -0.3, 1.0]])
    frames = [MocapFrame(k * 0.01, positions.copy(), np.tile([0, 0, 0, 1.0], (3, 1)),
                         np.ones(3, bool)) for k in range(n_frames)]
    out = _injector(mocap_dropout_prob=p).filter_mocap(frames)
    invalid = ~np.array([f.valid for f in out])  # (frames, drones)
    lo, hi = _binomial_band(p, n_frames)
    assert np.all((invalid.mean(axis=0) > lo) & (invalid.mean(axis=0) < hi))  # every drone
    lo2, hi2 = _binomial_band(p * p, n_frames)
    assert lo2 < (invalid[:, 0] & invalid[:, 1]).mean() < hi2  # independent draws per drone
    assert all(np.array_equal(f.positions, positions) for f in out)  # only marked, not moved
    assert all(f.valid.all() for f in _injector().filter_mocap(frames))


def test_a_fault_without_a_drone_index_hits_the_first_follower():
    assert victim(None, 3, leader=0) == 1 and victim(None, 3, leader=2) == 0
    assert victim(2, 3, leader=0) == 2
    injector = _injector(follower_link_loss_start_s=0.0, follower_link_loss_duration_s=1.0,
                         mocap_dropout_start_s=0.0, mocap_dropout_duration_s=1.0)
    assert list(injector.link_ok(0.5)) == [True, False, True]
    frame = MocapFrame(0.5, np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1)), np.ones(3, bool))
    assert list(injector.filter_mocap([frame])[0].valid) == [True, False, True]


# --- in the simulator's loop ---------------------------------------------------------------------


def test_the_hovering_leader_detects_the_tag_without_faults(clean):
    backend, detections = clean
    assert backend.frames_rendered > 60 and len(detections) > 50


def test_dropped_frames_never_reach_the_pi(clean):
    backend, detections = hover({"faults.frame_drop_prob": 1.0}, until_s=1.5)
    assert backend.frames_rendered == 0 and detections == []
    half, _ = hover({"faults.frame_drop_prob": 0.5})
    ratio = half.frames_rendered / clean[0].frames_rendered
    assert 0.35 < ratio < 0.75  # fewer frames dropped as skipped when the Pi is busy


def test_latency_spikes_delay_every_detection_and_skip_the_frames_behind_them(clean):
    spike_s = 0.2
    backend, detections = hover({"faults.latency_spike_prob": 1.0,
                                 "faults.latency_spike_s": spike_s})
    latency = backend.scenario.vision.latency
    assert detections
    lags = np.array([d.t_arrival - d.t_capture for d in detections])
    assert np.all(lags >= latency.readout_s + spike_s)
    clean_lags = np.array([d.t_arrival - d.t_capture for d in clean[1]])
    assert np.all(clean_lags < latency.readout_s + spike_s)
    # The Pi is busy for the spike: at most one frame in every (readout + spike) is taken.
    assert backend.frames_rendered <= 3.0 / spike_s + 1
    assert backend.frames_rendered < 0.4 * clean[0].frames_rendered


def test_whole_frame_occlusion_stops_detections_for_its_window_then_they_resume():
    start, duration = 1.2, 0.8
    _, detections = hover({"faults.tag_occlusion_start_s": start,
                           "faults.tag_occlusion_duration_s": duration,
                           "faults.whole_frame_occlusion": True})
    captured = np.array([d.t_capture for d in detections])
    assert np.any(captured < start)
    assert not np.any((captured >= start) & (captured < start + duration))
    assert np.any(captured > start + duration)


def test_per_frame_mocap_dropouts_reach_the_ground_station_as_invalid_samples():
    scenario = load_scenario().with_overrides(**{"faults.mocap_dropout_prob": 0.25,
                                                 "mocap.dropout_prob": 0.0,
                                                 "faults.frame_drop_prob": 1.0})  # no frames
    backend = SimBackend(scenario, 0, HOVER_START, np.zeros(3))
    valid = np.concatenate([[f.valid for f in backend.advance(t / 10).mocap]
                            for t in range(1, 31)])
    lo, hi = _binomial_band(0.25, len(valid))
    assert np.all(((~valid).mean(axis=0) > lo) & ((~valid).mean(axis=0) < hi))
