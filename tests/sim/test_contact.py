"""Contact: landing on the pad and riding it, crashes, floor landings, drone-drone collisions."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.interface import Mode
from swarmhive.sim.contact import DroneStatus, PairContacts, classify_touch
from swarmhive.sim.world import World

SLOTS = np.array([[0.0, 0.0], [0.0, 0.22], [0.0, -0.22]])  # leader centre, followers beside
PAD_H = 0.70


def world_on_pad(**overrides) -> World:
    """The swarm sitting on the pad's slots at t = 0, the robot at the origin heading +x; a
    0.40 m pad on a 0.40 m robot, whatever the paper profile says. No touchdown scatter
    unless asked: these tests check where the feet strike."""
    scenario = load_scenario().with_overrides(**{
        "robot.path.kind": "stationary", "robot.path.start_delay_s": 0.0,
        "robot.path.accel_mps2": 0.5, "pad.radius_m": 0.40, "pad.edge_margin_m": 0.03,
        "robot.body_radius_m": 0.40, "sim.touchdown_scatter_m_per_mps": 0.0, **overrides})
    start = np.column_stack([SLOTS, np.full(3, PAD_H)])
    return World(scenario, np.random.default_rng(0), start, np.zeros(3))


def fly_over_pad(world: World, offsets_xy: np.ndarray, height: float, seconds: float) -> None:
    """Track points given in the platform frame (robot heading +x), streamed at 50 Hz."""
    t_end = world.t + seconds
    while world.t < t_end - 1e-9:
        p = world.platform_state()
        goal = np.column_stack([p.position[0] + offsets_xy[:, 0], p.position[1] + offsets_xy[:, 1],
                                np.full(len(offsets_xy), p.position[2] + height)])
        world.set_setpoints(np.full(3, int(Mode.FULL_STATE)), goal, np.tile(p.velocity, (3, 1)),
                            np.zeros((3, 3)), np.zeros(3))
        world.step_to(world.t + 0.02)


def cut(world: World, which=slice(None)) -> None:
    c = world.controller
    modes = c.modes.copy()
    modes[which] = Mode.CUT
    world.set_setpoints(modes, c.target_position.copy(), c.target_velocity.copy(),
                        c.target_acceleration.copy(), c.target_yaw.copy())


def test_swarm_starting_on_the_pad_rests_there():
    world = world_on_pad()
    assert np.all(world.status == DroneStatus.LANDED_PAD)
    assert np.all(np.isnan(world.touchdown_xy))  # nothing landed yet
    world.step_to(1.0)
    np.testing.assert_allclose(world.positions[:, 2], PAD_H)


def test_cut_above_the_pad_drops_onto_it_and_records_the_touchdown_point():
    world = world_on_pad()
    aim = SLOTS + [0.05, -0.03]
    fly_over_pad(world, aim, 0.06, 4.0)
    assert np.all(world.status == DroneStatus.FLYING)
    t_cut = world.t
    cut(world)
    world.step_to(world.t + 1.0)
    assert np.all(world.status == DroneStatus.LANDED_PAD)
    np.testing.assert_allclose(world.touchdown_xy, aim, atol=0.01)
    # A 6 cm drop takes sqrt(2 h / g) ~ 0.11 s (plus the spinning-down rotors).
    assert np.all((world.touchdown_time > t_cut + 0.08) & (world.touchdown_time < t_cut + 0.3))


def test_landing_on_the_moving_robot_records_platform_frame_touchdown_and_rides_along():
    world = world_on_pad(**{"robot.path.kind": "line", "robot.path.speed_mps": 0.5})
    fly_over_pad(world, SLOTS, 0.08, 6.0)  # the robot is at 0.5 m/s by now
    cut(world)
    world.step_to(world.t + 0.5)
    assert np.all(world.status == DroneStatus.LANDED_PAD)
    # Relative to the pad the drones fell almost straight: the slots within 3 cm.
    np.testing.assert_allclose(world.touchdown_xy, SLOTS, atol=0.03)
    world.step_to(world.t + 3.0)
    p = world.platform_state()
    np.testing.assert_allclose(world.positions[:, :2], p.position[:2] + world.touchdown_xy,
                               atol=1e-12)
    np.testing.assert_allclose(world.velocities, np.tile(p.velocity, (3, 1)), atol=1e-12)
    assert p.position[0] > 3.0  # and the robot did drive on


def test_touching_down_beyond_the_pad_edge_is_a_crash():
    world = world_on_pad()
    aim = SLOTS.copy()
    aim[1] = [0.0, 0.39]  # beyond radius 0.40 - edge margin 0.03
    fly_over_pad(world, aim, 0.06, 4.0)
    cut(world)
    world.step_to(world.t + 1.0)
    assert world.status[1] == DroneStatus.CRASHED
    assert world.status[0] == DroneStatus.LANDED_PAD and world.status[2] == DroneStatus.LANDED_PAD
    assert np.isnan(world.touchdown_xy[1]).all()


def test_flying_into_the_robots_side_is_a_crash_and_stops_the_motors():
    world = world_on_pad()
    fly_over_pad(world, SLOTS + [-1.0, 0.0], 0.5, 4.0)  # 1 m behind the robot, 0.5 m above pad
    fly_over_pad(world, SLOTS + [-1.0, 0.0], -0.3, 3.0)  # down below the pad's level
    assert np.all(world.status == DroneStatus.FLYING)
    fly_over_pad(world, SLOTS + [0.0, 0.0], -0.3, 3.0)  # and forward into the cylinder
    assert np.all(world.status == DroneStatus.CRASHED)
    assert not world.controller.armed.any()
    frozen = world.positions.copy()
    world.step_to(world.t + 1.0)
    np.testing.assert_array_equal(world.positions, frozen)


def test_falling_onto_the_floor_crashes_from_high_and_lands_from_low():
    world = world_on_pad()
    fly_over_pad(world, SLOTS + [-1.5, 0.0], 0.8, 5.0)  # 1.5 m up, away from the robot
    c = world.controller
    target = c.target_position.copy()
    target[2, 2] = 0.06  # follower 3R down to 6 cm above the floor
    world.set_setpoints(c.modes.copy(), target, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3))
    world.step_to(world.t + 4.0)
    cut(world)
    world.step_to(world.t + 1.5)
    assert world.status[0] == DroneStatus.CRASHED  # 1.5 m fall: 5.4 m/s at the floor
    assert world.status[2] == DroneStatus.LANDED_FLOOR  # 6 cm drop: 1.1 m/s
    assert world.positions[2, 2] == 0.0


def test_drone_resting_on_the_floor_at_start_is_idle_not_crashed():
    scenario = load_scenario()
    start = np.array([[-3.0, 0.0, 0.0], [-3.0, 0.5, 0.0], [-3.0, -0.5, 0.0]])
    world = World(scenario, np.random.default_rng(0), start, np.zeros(3))
    world.step_to(2.0)
    assert np.all(world.status == DroneStatus.IDLE)
    np.testing.assert_array_equal(world.positions, start)


def test_drone_drone_contact_is_recorded_once_per_episode():
    world = world_on_pad()
    fly_over_pad(world, SLOTS + [-1.0, 0.0], 0.5, 4.0)
    assert world.collisions == []
    assert world.min_separation_m == pytest.approx(0.22 - 0.19, abs=0.005)  # slots - radii
    apart = SLOTS + [-1.0, 0.0]
    apart[0] = [-0.2, 0.0]  # the leader out of the way first
    fly_over_pad(world, apart, 0.5, 2.0)
    meet = apart.copy()
    meet[1], meet[2] = [-1.0, 0.05], [-1.0, -0.05]  # followers 10 cm apart < 0.14 m radii
    fly_over_pad(world, meet, 0.5, 3.0)
    assert len(world.collisions) == 1
    t, i, j = world.collisions[0]
    assert (i, j) == (1, 2) and 0.0 < t < world.t
    assert world.min_separation_m == pytest.approx(0.1 - 0.14, abs=0.01)
    fly_over_pad(world, apart, 0.5, 3.0)  # apart again
    fly_over_pad(world, meet, 0.5, 3.0)  # and a second contact
    assert len(world.collisions) == 2


def test_classify_touch_outcomes():
    common = dict(pad_height=0.7, pad_radius=0.4, edge_margin=0.03, robot_radius=0.4,
                  body_radius=np.full(6, 0.07), crash_speed=2.0)
    heights = np.array([0.699, 0.699, 0.699, 0.3, 0.0, 0.0])
    distances = np.array([0.2, 0.39, 0.2, 0.45, 2.0, 2.0])
    speeds = np.array([1.0, 1.0, 3.0, 0.5, 1.0, 4.0])
    status = classify_touch(heights, distances, speeds, **common)
    expected = [DroneStatus.LANDED_PAD, DroneStatus.CRASHED, DroneStatus.CRASHED,
                DroneStatus.CRASHED, DroneStatus.LANDED_FLOOR, DroneStatus.CRASHED]
    np.testing.assert_array_equal(status, expected)
    airborne = classify_touch(np.array([1.0, 0.3]), np.array([0.1, 1.0]), np.zeros(2),
                              **{**common, "body_radius": np.full(2, 0.07)})
    np.testing.assert_array_equal(airborne, [DroneStatus.FLYING, DroneStatus.FLYING])


def test_pair_contacts_need_overlap_of_the_body_radii():
    pairs = PairContacts(np.array([0.07, 0.12]))
    pairs.update(0.0, np.array([[0.0, 0.0, 1.0], [0.2, 0.0, 1.0]]).T, np.ones(2, dtype=bool))
    assert pairs.collisions == [] and pairs.min_clearance_m == pytest.approx(0.01)
    pairs.update(0.1, np.array([[0.0, 0.0, 1.0], [0.18, 0.0, 1.0]]).T, np.ones(2, dtype=bool))
    assert pairs.collisions == [(0.1, 0, 1)]


def test_small_and_large_swarms_find_the_same_contacts():
    rng = np.random.default_rng(5)
    positions = rng.uniform(0.0, 1.5, (3, 40))
    airborne = rng.random(40) < 0.8
    radii = np.where(rng.random(40) < 0.5, 0.07, 0.12)
    gram, pairwise = PairContacts(radii), PairContacts(radii)
    pairwise.GRAM_ABOVE_N = 1000  # force the pair-difference path
    for t, shift in enumerate((0.0, 0.01, 0.02)):
        gram.update(float(t), positions + shift * t, airborne)
        pairwise.update(float(t), positions + shift * t, airborne)
    assert gram.collisions == pairwise.collisions and len(gram.collisions) > 0
    assert gram.min_clearance_m == pytest.approx(pairwise.min_clearance_m, abs=1e-12)


def test_touchdown_scatter_grows_with_the_impact_speed():
    """The bounce scatter is k x impact speed per axis: measured over many seeded drops."""
    k = 0.02
    spreads = {}
    for height in (0.03, 0.12):
        strikes = []
        for seed in range(12):
            world = world_on_pad(**{"sim.touchdown_scatter_m_per_mps": k})
            world._touchdown_rng = np.random.default_rng(seed)
            fly_over_pad(world, SLOTS, height, 3.0)
            cut(world)
            world.step_to(world.t + 0.6)
            assert np.all(world.status == DroneStatus.LANDED_PAD)
            strikes.append(world.touchdown_xy - SLOTS)
        spreads[height] = np.std(np.concatenate(strikes))
    # Free fall from h strikes at sqrt(2 g h): 0.77 and 1.53 m/s, scatter 1.5 and 3.1 cm.
    assert spreads[0.03] == pytest.approx(k * np.sqrt(2 * 9.81 * 0.03), rel=0.35)
    assert spreads[0.12] == pytest.approx(k * np.sqrt(2 * 9.81 * 0.12), rel=0.35)
    assert spreads[0.12] > 1.5 * spreads[0.03]


def test_a_pad_overhanging_the_robot_is_solid_out_to_its_own_radius():
    # A 0.72 m pad for ten drones on a 0.5 m robot: a drone touching down at 0.57 m (outside
    # the robot's body plus its own radius) lands on the overhang; past the rim it crashes;
    # a drone flying under the overhang, well below its top, touches nothing.
    common = dict(pad_height=0.7, pad_radius=0.72, edge_margin=0.03, robot_radius=0.5,
                  body_radius=np.full(3, 0.07), crash_speed=2.0)
    status = classify_touch(np.array([0.699, 0.699, 0.4]), np.array([0.57, 0.71, 0.65]),
                            np.full(3, 1.0), **common)
    np.testing.assert_array_equal(status, [DroneStatus.LANDED_PAD, DroneStatus.CRASHED,
                                           DroneStatus.FLYING])
