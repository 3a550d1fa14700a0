"""CflibBackend flown with the real cflib against the simulator's CRTP endpoint (loopback).

Every safety path ends with every drone on the floor with its motors off, or cut."""

from __future__ import annotations

import json
import signal
import time
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("cflib")
zmq = pytest.importorskip("zmq")

from swarmhive.hardware.camera_node import DetectionReceiver  # noqa: E402
from swarmhive.hardware.cflib_backend import CflibBackend, SafetyStop  # noqa: E402
from swarmhive.hardware.dry_run import dry_run  # noqa: E402
from swarmhive.hardware.safety import SafetyLimits, SafetyState  # noqa: E402
from swarmhive.hardware.swarm_file import parse_swarm  # noqa: E402
from swarmhive.mission.interface import Mode, SwarmCommand, check_backend  # noqa: E402
from tests.hardware.conftest import START, CameraHeartbeats, free_tcp_port  # noqa: E402

HOVER_M = 0.5
FLOOR_M = 0.08  # a drone below this height counts as on the floor


class SwitchablePoses:
    """The simulator's motion capture, with a switch that silences it (a Vicon outage)."""

    def __init__(self, source):
        self.source, self.silent = source, False

    def poll(self):
        frames = self.source.poll()
        return [] if self.silent else frames

    def close(self):
        self.source.close()


def make_backend(sim, detections=None, limits=None, install_sigint=False, poses=None):
    swarm = parse_swarm(sim.crazyflies_document())
    # a brisk 0.5 m/s safety descent keeps these tests short
    limits = limits or replace(swarm.safety, land_speed_mps=0.5)
    return CflibBackend(swarm, poses or sim.pose_source(), detections, limits,
                        install_sigint=install_sigint,
                        t0_monotonic=sim.clock_origin_monotonic)


def hover_command(backend, height=HOVER_M) -> SwarmCommand:
    targets = START + [0.0, 0.0, height]
    return SwarmCommand.hold(backend.now(), np.full(3, Mode.FULL_STATE), targets, np.zeros(3))


def fly_up(backend, sim, seconds=1.6):
    end = backend.now() + seconds
    while backend.now() < end:
        backend.send(hover_command(backend))
        backend.advance(backend.now() + 0.02)
    assert np.all(sim.world.positions[:, 2] > HOVER_M - 0.1), sim.world.positions


def run_until_safety_stop(backend, timeout_s=8.0) -> str:
    """Keep the ground-station loop going (its commands are ignored) until every drone is down."""
    end = backend.now() + timeout_s
    while backend.now() < end:
        backend.send(hover_command(backend))
        try:
            backend.advance(backend.now() + 0.02)
        except SafetyStop as stop:
            return stop.reason
    raise AssertionError(f"no SafetyStop within {timeout_s} s (state {backend.safety.state})")


def assert_all_down(sim, cut_ok=False, timeout_s=2.0):
    """Every drone on the floor with its motors off (or cut), within `timeout_s`."""
    world = sim.world
    deadline = time.monotonic() + timeout_s
    allowed = {int(Mode.IDLE), int(Mode.CUT)} if cut_ok else {int(Mode.IDLE)}
    while time.monotonic() < deadline:
        with sim.server.lock:
            low = bool(np.all(world.positions[:, 2] < FLOOR_M))
            off = all(int(m) in allowed for m in world.controller.modes)
        if low and off:
            return
        time.sleep(0.05)
    raise AssertionError(f"not all down: z={world.positions[:, 2]}, modes={world.controller.modes}")


def test_backend_passes_the_conformance_check_and_prepares_estimators(sitl):
    backend = make_backend(sitl)
    try:
        check_backend(backend)
        backend.prepare(timeout_s=5.0)
        assert all(link.estimator_converged() for link in backend.links)
        assert np.all(backend.link_ok())
        assert not any(d.flying for d in sitl.server.drones), "the check armed or flew a drone"
    finally:
        backend.close()


def test_first_ctrl_c_lands_every_drone(sitl):
    backend = make_backend(sitl, install_sigint=True)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        signal.raise_signal(signal.SIGINT)  # the handler the backend installed
        assert backend.safety.state == SafetyState.LANDING
        assert "Ctrl-C" in run_until_safety_stop(backend)
        assert_all_down(sitl)
        assert not any(d.locked for d in sitl.server.drones), "a landing must not cut"
    finally:
        backend.close()


def test_second_ctrl_c_cuts_every_motor_at_once(sitl):
    backend = make_backend(sitl, install_sigint=True)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        signal.raise_signal(signal.SIGINT)
        backend.advance(backend.now() + 0.1)
        signal.raise_signal(signal.SIGINT)
        assert backend.safety.state == SafetyState.CUT
        time.sleep(0.1)
        assert all(d.locked for d in sitl.server.drones), "every drone emergency-stopped"
        assert_all_down(sitl, cut_ok=True)  # they fall 0.5 m onto the floor
        with pytest.raises(SafetyStop):
            backend.advance(backend.now() + 0.02)
    finally:
        backend.close()


def test_motion_capture_silence_lands_every_drone(sitl):
    poses = SwitchablePoses(sitl.pose_source())
    backend = make_backend(sitl, poses=poses)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        poses.silent = True
        assert "motion capture silent" in run_until_safety_stop(backend)
        assert_all_down(sitl)
    finally:
        backend.close()


def test_leader_camera_silence_lands_every_drone(sitl):
    camera = CameraHeartbeats()
    receiver = DetectionReceiver(camera.address)
    backend = make_backend(sitl, detections=receiver)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        assert backend.safety.state == SafetyState.NOMINAL, backend.safety.reason
        camera.stop()  # the Pi's node dies
        assert "camera silent" in run_until_safety_stop(backend)
        assert_all_down(sitl)
    finally:
        camera.close()
        backend.close()
        receiver.close()


def test_radio_link_loss_lands_the_others_and_the_lost_drone_stops_its_motors(sitl):
    backend = make_backend(sitl)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        sitl.server.drop_link(2)
        assert "radio link lost to drone 2" in run_until_safety_stop(backend)
        assert_all_down(sitl, timeout_s=3.0)  # drone 2: its commander watchdog, 2 s
    finally:
        backend.close()


def test_geofence_breach_lands_when_configured_to_and_clips_otherwise(sitl):
    limits = SafetyLimits(fence_min_m=(-4.0, -1.0, -0.1), fence_max_m=(0.0, 1.0, 1.5),
                          breach_action="land", land_speed_mps=0.5)
    backend = make_backend(sitl, limits=limits)
    try:
        backend.prepare(timeout_s=5.0)
        fly_up(backend, sitl)
        breach = hover_command(backend)
        breach = SwarmCommand.hold(breach.t, breach.modes, breach.positions + [0, 0, 2.0],
                                   breach.yaws)  # 2.5 m: above the 1.5 m ceiling
        backend.send(breach)
        assert backend.safety.state == SafetyState.LANDING
        assert "geofence" in run_until_safety_stop(backend)
        assert np.all(sitl.world.positions[:, 2] < 1.5), "the breaching setpoint was flown"
        assert_all_down(sitl)
    finally:
        backend.close()


def test_dry_run_reports_links_batteries_mocap_and_camera_without_arming(sitl):
    sitl.server.drones[1].vbat_v = 3.6  # below crazyswarm2's 3.8 V warning
    backend = make_backend(sitl, detections=DetectionReceiver(f"tcp://127.0.0.1:{free_tcp_port()}"))
    try:
        report = dry_run(backend, wait_s=1.0)
        lines = {c.name: c for c in report.checks}
        assert all(lines[f"link {n}"].ok for n in backend.drone_names)
        assert lines["battery leader"].ok and not lines["battery follower_2L"].ok
        assert "3.60 V" in lines["battery follower_2L"].detail
        assert lines["motion capture"].ok, lines["motion capture"].detail
        assert not lines["leader camera"].ok, "no camera node is running"
        assert not report.ok
        assert not any(d.arming_requests or d.flying for d in sitl.server.drones)
        assert np.all(sitl.world.positions[:, 2] < 0.01)
        json.dumps([c.line() for c in report.checks])
    finally:
        backend.close()
        backend.detections.close()


def test_toc_cache_is_written_on_first_connection_and_used_on_the_next(sitl, tmp_path,
                                                                       monkeypatch):
    """The tables cflib downloads from each drone land in the cache folder; a second
    connection finds them there (cflib reads a cached table instead of fetching it)."""
    from swarmhive.hardware.link import default_toc_cache

    monkeypatch.setenv("SWARMHIVE_TOC_CACHE", str(tmp_path / "toc"))
    cache = default_toc_cache()
    assert cache == str(tmp_path / "toc") and (tmp_path / "toc").is_dir()
    swarm = parse_swarm(sitl.crazyflies_document())

    def connect_once() -> int:
        backend = CflibBackend(swarm, sitl.pose_source(), None, install_sigint=False,
                               t0_monotonic=sitl.clock_origin_monotonic, rw_cache=cache)
        try:
            backend.prepare(timeout_s=5.0)
        finally:
            backend.close()
        return sum(d.packets_received for d in sitl.server.drones)

    first = connect_once()
    cached = sorted(p.name for p in (tmp_path / "toc").iterdir())
    assert cached and all(name.endswith(".json") for name in cached), cached
    second = connect_once() - first
    assert second < first, f"the second connection fetched as much ({second} >= {first} packets)"


def test_a_battery_under_voltage_critical_for_the_hold_time_is_reported_flat(sitl):
    """pm.vbat under the swarm file's voltage_critical (3.7 V) without a break for
    battery_critical_hold_s: that drone, and only it, is reported flat to the ground station
    (which lands it); a brief sag is not."""
    backend = make_backend(sitl)
    try:
        backend.prepare(timeout_s=5.0)
        hold_s = backend.limits.battery_critical_hold_s
        sitl.server.drones[2].vbat_v = 3.6
        t_low = backend.now()
        first_flat = None
        while backend.now() < t_low + hold_s + 0.6:
            obs = backend.advance(backend.now() + 0.05)
            assert not obs.battery_critical[:2].any()
            if obs.battery_critical[2] and first_flat is None:
                first_flat = obs.t
        assert first_flat is not None, "a flat battery was never reported"
        assert first_flat - t_low >= hold_s, "reported before the hold time"
        sitl.server.drones[2].vbat_v = 4.0  # a sag that ends: the report clears
        end = backend.now() + 0.5
        while backend.now() < end:
            obs = backend.advance(backend.now() + 0.05)
        assert not obs.battery_critical.any()
    finally:
        backend.close()


def test_fly_to_start_layers_the_drones_so_mirrored_paths_back_do_not_collide(sitl):
    """The followers rest mirrored (as on a pad the robot turned round while they rode it):
    their straight paths back cross. Flown at one height they would meet head on."""
    from swarmhive.hardware.cflib_backend import transit_heights

    document = sitl.crazyflies_document()
    robots = document["robots"]
    robots["follower_2L"]["initial_position"], robots["follower_3R"]["initial_position"] = (
        robots["follower_3R"]["initial_position"], robots["follower_2L"]["initial_position"])
    swarm = parse_swarm(document)
    backend = CflibBackend(swarm, sitl.pose_source(), None,
                           replace(swarm.safety, land_speed_mps=0.5), install_sigint=False,
                           t0_monotonic=sitl.clock_origin_monotonic)
    try:
        backend.prepare(timeout_s=5.0)
        backend.fly_to_start()
    finally:
        backend.close()
    assert sitl.world.collisions == [], sitl.world.collisions
    np.testing.assert_allclose(sitl.world.positions[:, :2], backend.starts[:, :2], atol=0.15)
    layers = transit_heights(1.1, 3, 0.25, 2.4)
    np.testing.assert_allclose(layers, [1.1, 1.35, 1.6])
    squeezed = transit_heights(1.1, 11, 0.25, 2.4)  # ten layers would reach 3.6 m
    assert squeezed[0] == 1.1 and squeezed[-1] == pytest.approx(2.4)
    assert np.all(np.diff(squeezed) == pytest.approx(0.13))
