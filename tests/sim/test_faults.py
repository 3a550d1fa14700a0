"""The fault injector: each fault does what the scenario's `faults` section says, seeded."""

import numpy as np
import pytest

from swarmhive.config import FaultSpec, load_scenario
from swarmhive.mission.interface import MocapFrame, TagDetection
from swarmhive.sim.faults import OCCLUDER_GREY, FaultInjector, TurningRobot
from swarmhive.sim.robot import Robot
from swarmhive.sim.world import World


def _injector(**fields) -> FaultInjector:
    return FaultInjector(FaultSpec(**fields), np.random.default_rng(1), n_drones=3, leader=0)


def _detection(t: float) -> TagDetection:
    return TagDetection(t, t + 0.05, 0, np.array([0.0, 0.0, 2.0]), np.eye(3), np.zeros((4, 2)))


def test_occlusion_covers_the_tag_region_and_leaves_the_rest_of_the_frame():
    injector = _injector(tag_occlusion_start_s=1.0, tag_occlusion_duration_s=0.5)
    image = np.full((480, 640), 200, np.uint8)
    corners = np.array([[300.0, 200.0], [340.0, 200.0], [340.0, 240.0], [300.0, 240.0]])
    before = injector.corrupt_frame(0.5, image, lambda: corners)
    during = injector.corrupt_frame(1.2, image, lambda: corners)
    assert np.array_equal(before, image)
    assert during[220, 320] == OCCLUDER_GREY  # the tag's centre
    assert during[200 - 9, 320] == OCCLUDER_GREY  # its white border, within the 1.5x occluder
    assert during[100, 100] == 200 and during[400, 600] == 200  # the rest of the scene
    assert (during == OCCLUDER_GREY).sum() == pytest.approx(60 * 60, rel=0.1)


def test_occlusion_bursts_last_the_chosen_number_of_frames():
    injector = _injector(tag_occlusion_burst_prob=0.02, tag_occlusion_burst_frames=12)
    covered = np.array([injector.occluded(k / 30) for k in range(30_000)])
    starts = np.flatnonzero(np.diff(covered.astype(int)) == 1) + 1
    ends = np.flatnonzero(np.diff(covered.astype(int)) == -1) + 1
    lengths = ends - starts[: len(ends)]
    assert np.all(lengths % 12 == 0)  # bursts that follow each other merge, in whole bursts
    assert np.median(lengths) == 12


def test_blur_burst_smears_edges_only_inside_its_window():
    injector = _injector(blur_start_s=1.0, blur_duration_s=0.5, blur_px=10)
    image = np.zeros((48, 64), np.uint8)
    image[:, 32:] = 255
    assert np.array_equal(injector.corrupt_frame(0.0, image, lambda: None), image)
    blurred = injector.corrupt_frame(1.1, image, lambda: None)
    ramp = blurred[24, 24:40]
    assert ramp.min() == 0 and ramp.max() == 255
    assert np.count_nonzero((ramp > 0) & (ramp < 255)) >= 8  # a 10 px ramp across the edge


def test_leader_stream_cut_delay_and_reorder():
    cut = _injector(leader_link_cut_start_s=1.0, leader_link_cut_duration_s=1.0)
    assert cut.leader_stream(_detection(1.2)) == []
    assert len(cut.leader_stream(_detection(2.5))) == 1
    delayed = _injector(leader_link_delay_start_s=0.0, leader_link_delay_duration_s=5.0,
                        leader_link_delay_s=0.3)
    (late,) = delayed.leader_stream(_detection(1.0))
    assert late.t_arrival == pytest.approx(1.05 + 0.3, abs=1e-12)
    reorder = _injector(leader_link_reorder_prob=1.0, leader_link_reorder_max_s=0.2)
    arrivals = [reorder.leader_stream(_detection(k / 30))[0].t_arrival for k in range(300)]
    assert np.any(np.diff(arrivals) < 0)  # some arrive before an earlier frame's detection
    assert max(a - (k / 30 + 0.05) for k, a in enumerate(arrivals)) <= 0.2


@pytest.mark.parametrize("kind", ["other_id", "mirrored", "displaced"])
def test_false_detections_are_added_beside_the_real_one(kind):
    injector = _injector(false_detection_prob=1.0, false_detection_kind=kind,
                         false_detection_offset_m=0.5)
    real, false = injector.leader_stream(_detection(1.0))
    assert real.tag_id == 0
    if kind == "other_id":
        assert false.tag_id == 1
    elif kind == "mirrored":
        assert false.tag_id == 0 and np.allclose(false.position_m, real.position_m)
        assert np.linalg.det(false.rotation) == pytest.approx(1.0)
        assert false.rotation[2, 2] == pytest.approx(-1.0)  # the tag's normal turned around
    else:
        assert false.tag_id == 0 and np.linalg.norm(false.position_m - real.position_m) > 0.01


def _frames(n_frames: int) -> list[MocapFrame]:
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.0, -0.3, 1.0]])
    return [MocapFrame(k * 0.01, positions + [k * 0.01, 0, 0], np.tile([0, 0, 0, 1.0], (3, 1)),
                       np.ones(3, bool)) for k in range(n_frames)]


def test_mocap_freeze_resends_the_first_pose_as_valid_and_swap_exchanges_rows():
    frozen = _injector(mocap_freeze_drone=2, mocap_freeze_start_s=0.1,
                       mocap_freeze_duration_s=0.1).filter_mocap(_frames(30))
    assert np.all(frozen[15].positions[2] == frozen[10].positions[2]) and frozen[15].valid[2]
    assert frozen[25].positions[2, 0] == pytest.approx(0.25)  # the window is over
    swapped = _injector(mocap_swap_at_s=0.1, mocap_swap_drones=(0, 1)).filter_mocap(_frames(20))
    assert swapped[5].positions[0, 1] == 0.0 and swapped[15].positions[0, 1] == 0.3
    lost = _injector(mocap_dropout_drone=1, mocap_dropout_start_s=0.05,
                     mocap_dropout_duration_s=0.1).filter_mocap(_frames(20))
    assert [f.valid[1] for f in lost[4:7]] == [True, False, False]
    assert all(f.valid[0] and f.valid[2] for f in lost)


def test_follower_link_loss_hits_its_drone_in_its_window_only():
    injector = _injector(follower_link_loss_start_s=1.0, follower_link_loss_duration_s=2.0,
                         follower_link_loss_drone=2)
    assert injector.link_ok(0.5).all()
    assert list(injector.link_ok(1.5)) == [True, True, False]
    assert injector.link_ok(3.0).all()


def test_gust_starts_near_the_pad_and_stops_after_its_duration():
    injector = _injector(gust_at_touchdown_mps=(2.0, 0.0, 0.0), gust_height_m=0.2,
                         gust_duration_s=0.5)
    assert injector.gust(1.0, np.array([0.5, 0.6, 0.5])) is None
    assert list(injector.gust(2.0, np.array([0.15, 0.6, 0.5]))) == [2.0, 0.0, 0.0]
    assert injector.gust(2.2, np.array([0.1, 0.1, 0.1])) is None
    assert list(injector.gust(2.6, np.array([0.0, 0.0, 0.0]))) == [0.0, 0.0, 0.0]


def test_turning_robot_keeps_its_speed_and_turns_at_the_asked_rate():
    scenario = load_scenario().with_overrides(**{"robot.path.kind": "line",
                                                 "robot.path.speed_mps": 1.0})
    robot = Robot(scenario.robot, scenario.pad)
    turning = TurningRobot(robot, 4.0, 0.5)
    before, at = robot.state(3.9), turning.state(4.0)
    assert np.allclose(turning.state(3.9).position, before.position)
    later = turning.state(6.0)
    assert later.yaw == pytest.approx(at.yaw + 0.5 * 2.0, abs=1e-6)
    assert later.yaw_rate == pytest.approx(0.5, abs=1e-6)
    assert np.linalg.norm(later.velocity) == pytest.approx(1.0, abs=1e-6)
    # Continuity: the position a few ms after the turn is the straight path's, within 1 mm.
    assert np.linalg.norm(turning.state(4.005).position - robot.state(4.005).position) < 1e-3


def test_weak_motor_needs_faster_rotors_to_hover():
    scenario = load_scenario().with_overrides(**{"faults.weak_motor_factor": 0.81,
                                                 "faults.weak_motor_drone": 1})
    start = np.array([[0.0, 0.0, 0.0], [0.0, 0.6, 0.0], [0.0, -0.6, 0.0]])
    world = World(scenario, np.random.default_rng(0), start + [-3, 0, 0], np.zeros(3))
    from swarmhive.mission.interface import Mode

    target = start + [-3, 0, 1.5]
    world.set_setpoints(np.full(3, Mode.FULL_STATE), target, np.zeros((3, 3)), np.zeros((3, 3)),
                        np.zeros(3))
    world.step_to(8.0)
    assert np.allclose(world.positions, target, atol=0.03)  # it still holds its height
    speeds = np.sqrt((world.rotor_speeds**2).mean(axis=1))  # (N, 4) rad/s -> (N,)
    # Same airframes for both followers: thrust ~ omega^2, so 1 / sqrt(0.81) = 1.11 faster.
    assert speeds[1] / speeds[2] == pytest.approx(1 / 0.9, rel=0.01)


def test_deaf_drone_brakes_to_its_last_setpoint_and_lands_there():
    """A follower losing its radio at 1.5 m/s with the hold_and_land firmware: its watchdog
    zeroes the stale velocity feed-forward (firmware.hold_after_s), so it brakes, tilt-limited,
    instead of running on to v / kp_pos past its last setpoint; its failsafe then lands it
    straight down from there."""
    from swarmhive.mission.interface import Mode, SwarmCommand
    from swarmhive.sim.backend import SimBackend

    loss_t, v = 4.0, 1.5
    scenario = load_scenario().with_overrides(**{"faults.follower_link_loss_drone": 1,
                                                 "faults.follower_link_loss_start_s": loss_t,
                                                 "faults.follower_link_loss_duration_s": 10.0,
                                                 "firmware.link_loss": "hold_and_land"})
    start = np.array([[-4.0, 0.0, 0.0], [-4.0, 1.0, 0.0], [-4.0, -1.0, 0.0]])
    backend = SimBackend(scenario, 0, start, np.zeros(3))
    firmware = scenario.firmware
    t, dt, track = 0.0, 0.02, []
    while t < 6.5:
        t = round(t + dt, 6)
        backend.advance(t)
        moving = 1.0 < t < 5.0  # climbing to 1 m while moving off, then steady at v for 3 s
        setpoints = start + [v * max(0.0, min(t, 5.0) - 1.0), 0.0, 1.0]
        velocities = np.tile([v if moving else 0.0, 0.0, 0.0], (3, 1))
        backend.send(SwarmCommand(t, np.full(3, Mode.FULL_STATE), setpoints, velocities,
                                  np.zeros((3, 3)), np.zeros(3)))
        track.append((t, *backend.world.positions[1]))
    track = np.array(track)
    last_x = start[1, 0] + v * (loss_t - dt - 1.0)  # the last setpoint it heard
    overrun = track[track[:, 0] > loss_t, 1].max() - last_x
    # Braking bound: the watchdog's delay, then the tilt-limited stop (firmware 20 deg), plus
    # about 0.1 s of attitude response. The stale setpoint ran it on 0.78 m here.
    tilt = scenario.controller_for(scenario.drones[1].vehicle).max_tilt_rad
    bound = v * firmware.hold_after_s + v**2 / (2 * 9.81 * np.tan(tilt)) + v * 0.1
    assert overrun < bound
    # The failsafe lands it from the setpoint it holds: 5 cm, at the blind-landing rate.
    landing = track[track[:, 0] > loss_t + firmware.land_after_s + 0.5]
    assert np.all(np.abs(landing[:, 1] - last_x) < 0.05)
    assert np.all(np.abs(landing[:, 2] - 1.0) < 0.05)
    rate = -np.polyfit(landing[:, 0], landing[:, 3], 1)[0]
    assert rate == pytest.approx(firmware.land_descent_mps, abs=0.05)


def test_a_stock_crazyflie_that_loses_its_radio_runs_on_levels_out_then_falls():
    """Stock firmware (the default): the stale full-state setpoint for 0.5 s, then level
    attitude with the height held (it coasts on, slowing only by drag), motors off at 2 s."""
    from swarmhive.mission.interface import Mode, SwarmCommand
    from swarmhive.sim.backend import SimBackend
    from swarmhive.sim.contact import DroneStatus

    loss_t, v = 4.0, 1.0
    scenario = load_scenario().with_overrides(**{"faults.follower_link_loss_drone": 1,
                                                 "faults.follower_link_loss_start_s": loss_t,
                                                 "faults.follower_link_loss_duration_s": 10.0})
    assert scenario.firmware.link_loss == "stock"
    start = np.array([[-4.0, 0.0, 0.0], [-4.0, 1.0, 0.0], [-4.0, -1.0, 0.0]])
    backend = SimBackend(scenario, 0, start, np.zeros(3))
    t, dt, track = 0.0, 0.02, []
    while t < 7.5:
        t = round(t + dt, 6)
        backend.advance(t)
        setpoints = start + [v * max(0.0, t - 1.0), 0.0, 1.0]  # climbing, then at v along x
        velocities = np.tile([v if t > 1.0 else 0.0, 0.0, 0.0], (3, 1))
        backend.send(SwarmCommand(t, np.full(3, Mode.FULL_STATE), setpoints, velocities,
                                  np.zeros((3, 3)), np.zeros(3)))
        track.append((t, *backend.world.positions[1], *backend.world.velocities[1]))
    track = np.array(track)
    levelled = track[(track[:, 0] > loss_t + 0.7) & (track[:, 0] < loss_t + 1.9)]
    # Level: coasting on (no position loop pulls it back to its setpoint, only drag slows it;
    # the stale feed-forward had taken it v / kp_pos past the setpoint at 0.3 m/s), height held.
    speed = levelled[:, 4]
    assert np.all(speed > 0.15) and np.all(np.diff(levelled[:, 1]) > 0)
    assert speed[-1] > 0.6 * speed[0]
    assert np.all(np.abs(levelled[:, 3] - 1.0) < 0.1)
    # Motors off at 2 s: it falls, and ends on the floor.
    assert track[-1, 3] < 0.1
    assert backend.world.status[1] in (DroneStatus.CRASHED, DroneStatus.LANDED_FLOOR)
    assert backend.world.status[0] == DroneStatus.FLYING  # the others fly on
