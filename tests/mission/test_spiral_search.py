"""The spiral search (mission.search_pattern, MethodSpec.search_pattern "spiral"): where it
flies while the tag has never been seen, what bounds it, and a tag it finds that the spin on
the spot does not. Flown in the kinematic world (no physics, no rendering)."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.hardware.safety import SafetyLimits, SafetyMonitor
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from swarmhive.mission.search_pattern import SpiralSearch
from tests.mission.kinematic_world import KinematicWorld, start_line

SCENARIO = load_scenario()
# AprilTag decodes a tag to about 70-80 degrees off its normal, and from its front only.
VIEW_ANGLE_DEG = 70.0


def fly(world: KinematicWorld, gs: GroundStation, max_t: float, each_tick=None) -> list[Phase]:
    dt = 1.0 / gs.config.mission.control_rate_hz
    t = 0.0
    while not gs.finished and t < max_t:
        t += dt
        command = gs.tick(world.advance(t))
        if each_tick is not None:
            each_tick(t, command)
        world.send(command)
    return [change.phase for change in gs.log.phases]


def never_seen(t: float) -> bool:
    return True


def with_pattern(pattern: str, method: str = "predictive", **mission):
    overrides = {f"methods.{method}.search_pattern": pattern}
    overrides.update({f"mission.{k}": v for k, v in mission.items()})
    return SCENARIO.with_overrides(**overrides)


@pytest.mark.parametrize("radius_m", [2.0, 1.2])
def test_the_spiral_keeps_every_goal_within_its_radius_and_the_lab_fence(radius_m):
    """A search that never sees the tag flies out to its radius and no farther: every drone's
    goal within mission.search_radius_m of where the swarm took off, for the whole flight up
    to the time-limit's abort; taken off in the middle of the default 6 x 6 m lab, no setpoint
    is one the geofence would clip."""
    scenario = with_pattern("spiral", search_radius_m=radius_m)
    start = start_line(scenario) + [3.0, 0.0, 0.0]  # the take-off area round the lab's origin
    world = KinematicWorld(scenario, start, occluded=never_seen)
    gs = GroundStation(scenario.ground_station, "predictive")
    centre = start[:, :2].mean(axis=0)
    fence = SafetyMonitor(SafetyLimits(), gs.n)
    reach, clipped = [], []

    def record(t, command):
        if gs.phase == Phase.SEARCH:
            reach.append(np.linalg.norm(gs.goals[:, :2] - centre, axis=1))
            clipped.append(not np.array_equal(fence.filter_command(t, command).positions,
                                              command.positions))

    phases = fly(world, gs, 70.0, record)
    reach = np.array(reach)
    assert len(reach) > 40 * scenario.mission.control_rate_hz  # searched until the abort
    assert reach.max() <= radius_m + 1e-9
    # It did fly out to its ring, the followers 2 x 28 cm ahead of and behind the leader.
    assert gs.spiral.outer_m == pytest.approx(np.sqrt(radius_m ** 2 - 0.56 ** 2))
    assert reach[:, gs.leader].max() > gs.spiral.outer_m - 0.02
    assert not any(clipped)
    assert phases[-2:] == [Phase.ABORT, Phase.DONE]  # the abort path still lands everyone
    assert gs.cut.all()


def test_a_tag_ahead_facing_away_is_found_by_the_spiral_and_not_by_the_spin():
    """The robot stands 1 m behind the swarm, its nose toward it: its tag faces away from the
    take-off area. Turning on the spot, the camera only ever sees the tag's back; the spiral's
    ring carries the leader beyond the robot, looking back inward, and the swarm lands."""
    start = start_line(SCENARIO) + [4.0, 0.0, 0.0]  # x = 1 m: the tag (x = 0.48) faces -x
    outcomes = {}
    for pattern in ("spin", "spiral"):
        scenario = with_pattern(pattern)
        world = KinematicWorld(scenario, start, max_view_angle_deg=VIEW_ANGLE_DEG)
        gs = GroundStation(scenario.ground_station, "predictive")
        phases = fly(world, gs, 70.0)
        outcomes[pattern] = (phases, world)
    spin_phases, _ = outcomes["spin"]
    assert Phase.TRACK not in spin_phases and spin_phases[-1] == Phase.DONE  # never found
    spiral_phases, world = outcomes["spiral"]
    assert spiral_phases[-1] == Phase.LANDED and world.landed.all()


def test_the_paper_method_may_fly_the_spiral_too():
    start = start_line(SCENARIO) + [4.0, 0.0, 0.0]
    scenario = with_pattern("spiral", method="paper")
    world = KinematicWorld(scenario, start, max_view_angle_deg=VIEW_ANGLE_DEG)
    gs = GroundStation(scenario.ground_station, "paper")
    assert fly(world, gs, 70.0)[-1] == Phase.LANDED


def test_the_spiral_flies_the_same_whatever_the_world():
    """The pattern comes from the ground station's config and motion capture only: two
    scenarios that differ in their robot and start fly identical searches while the tag is
    not seen, and the leader did fly (not a hover that any two worlds share)."""
    other = with_pattern("spiral").with_overrides(**{
        "robot.path.kind": "circle", "robot.path.speed_mps": 1.5,
        "robot.heading_rad": 2.0, "start.bearing_rad": 1.0})
    scenario = with_pattern("spiral")
    assert other.ground_station == scenario.ground_station
    world = KinematicWorld(scenario, start_line(scenario), occluded=never_seen)
    first = GroundStation(scenario.ground_station, "predictive")
    second = GroundStation(other.ground_station, "predictive")
    dt = 1.0 / scenario.mission.control_rate_hz
    for k in range(1, 600):
        obs = world.advance(k * dt)
        a, b = first.tick(obs), second.tick(obs)
        world.send(a)
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.yaws, b.yaws)
    assert first.phase == Phase.SEARCH
    assert np.linalg.norm(world.positions[first.leader, :2] - first.home[first.leader, :2]) > 0.5


def test_the_spiral_looks_outward_while_it_widens_then_back_in_on_every_other_ring_turn():
    mission = SCENARIO.mission
    beside = np.array([[0.0, 0.0], [0.0, 0.28], [0.0, -0.28]])  # the pad's row, opened 1x
    search = SpiralSearch(mission, np.zeros(2), np.zeros(2), 0.3, beside)
    assert search.outer_m == pytest.approx(np.sqrt(mission.search_radius_m ** 2 - 0.28 ** 2))
    for elapsed in np.arange(search.leg_s + 0.1, search.leg_s + search.ring_s, 0.5):
        p = search.at(elapsed)
        outward = np.arctan2(p.position_xy[1], p.position_xy[0])
        assert abs(np.angle(np.exp(1j * (p.look - outward)))) < 1e-9
    ring_turn_s = 2 * np.pi / min(mission.search_max_turn_rate_rad_s,
                                  mission.search_speed_mps / mission.search_radius_m)
    for turn, looks_in in ((0, True), (1, False), (2, True)):
        p = search.at(search.leg_s + search.ring_s + (turn + 0.5) * ring_turn_s)
        assert np.linalg.norm(p.position_xy) == pytest.approx(search.outer_m)
        inward = np.arctan2(-p.position_xy[1], -p.position_xy[0])
        assert (abs(np.angle(np.exp(1j * (p.look - inward)))) < 1e-9) == looks_in


def test_the_spiral_velocity_is_its_path_and_the_fastest_drone_keeps_the_search_speed():
    """The goal velocity fed forward is the derivative of the goals, and neither the fastest
    drone (the one farthest from the centre, here a follower 0.3 m outside the leader) nor
    the turn rate exceeds its bound; that follower stays within the radius."""
    mission = SCENARIO.mission
    offsets = np.array([[0.0, 0.0], [0.3, 0.2], [-0.2, -0.4]])
    search = SpiralSearch(mission, np.array([1.0, -2.0]), np.array([0.9, -2.0]), -1.0, offsets)
    assert search.farthest_m(search.outer_m) == pytest.approx(mission.search_radius_m)
    dt = 1e-3
    for elapsed in np.arange(0.05, 60.0, 0.37):
        p, q = search.at(elapsed), search.at(elapsed + dt)
        np.testing.assert_allclose((q.position_xy - p.position_xy) / dt, p.velocity_xy,
                                   atol=0.01)
        radius = float(np.linalg.norm(p.position_xy - search.centre))
        if elapsed > search.leg_s:
            rate = np.linalg.norm(p.velocity_xy) / np.hypot(radius, search.growth_per_rad)
            assert rate <= mission.search_max_turn_rate_rad_s + 1e-6
            assert rate * search.farthest_m(radius) <= mission.search_speed_mps * 1.05
