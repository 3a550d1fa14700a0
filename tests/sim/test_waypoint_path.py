"""Waypoint routes and the robot's initial heading: the route's geometry against its
construction (legs, fillets, corners), the robot's kinematics on it, and a heading that turns
the whole world of a path without changing it."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from swarmhive.config import PadSpec, RobotPath, RobotSpec
from swarmhive.config.loading import ScenarioError, load_scenario
from swarmhive.config.world import check_waypoint_route
from swarmhive.sim.robot import Robot
from swarmhive.sim.waypoint_path import WaypointPath

ROUTE = [(4.0, 0.0), (4.0, 5.0), (9.0, 5.0)]  # left 90 degrees, then right 90 degrees


def sample(r: Robot, t_end: float, dt: float):
    times = np.arange(0.0, t_end, dt)
    states = [r.state(t) for t in times]
    return (times, np.array([s.position for s in states]),
            np.array([s.velocity for s in states]), np.array([s.yaw for s in states]),
            np.array([s.yaw_rate for s in states]))


def test_a_route_is_unit_speed_continuous_and_rounds_each_corner_by_its_fillet():
    radius = 1.5
    route = WaypointPath(np.vstack([[0.0, 0.0], ROUTE]), radius)
    s = np.linspace(0.0, 20.0, 20001)
    xy = np.array([route.geometry(v)[:2] for v in s])
    heading = np.array([route.geometry(v)[2] for v in s])
    steps = np.hypot(*np.diff(xy, axis=0).T)
    np.testing.assert_allclose(steps, s[1] - s[0], rtol=1e-6)  # distance is arc length
    assert np.abs(np.diff(heading)).max() < 1e-3  # no kink anywhere
    # A 90-degree corner's fillet passes R (sqrt 2 - 1) inside the corner, never closer.
    for corner in ((4.0, 0.0), (4.0, 5.0)):
        nearest = np.hypot(*(xy - corner).T).min()
        assert nearest == pytest.approx(radius * (math.sqrt(2.0) - 1.0), abs=1e-3)
    # Past the last point, straight on along the last leg.
    x, y, h, k = route.geometry(30.0)
    assert (y, h, k) == pytest.approx((5.0, 0.0, 0.0)) and x > 9.0


@settings(max_examples=40, deadline=None)
@given(legs=st.lists(st.tuples(st.floats(2.0, 8.0), st.floats(-2.0, 2.0)), min_size=1,
                     max_size=5), radius=st.floats(0.3, 1.0))
def test_every_route_passes_by_every_waypoint_in_order(legs, radius):
    heading, points = 0.0, [np.zeros(2)]
    for length, turn in legs:
        points.append(points[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
        heading += turn
    try:
        check_waypoint_route([tuple(p) for p in points[1:]], radius)
    except ValueError:
        assume(False)  # a route the scenario refuses (legs too short for their fillets)
    route = WaypointPath(np.array(points), radius)
    s = np.linspace(0.0, sum(length for length, _ in legs) + 1.0, 4001)
    xy = np.array([route.geometry(v)[:2] for v in s])
    last_index = 0
    for k, point in enumerate(points[1:-1], start=1):
        turn = legs[k - 1][1]  # turned at the end of leg k - 1
        gap = np.hypot(*(xy - point).T)
        # The fillet's closest approach to its corner: R (1 / cos(turn / 2) - 1).
        assert gap.min() <= radius * (1.0 / math.cos(turn / 2.0) - 1.0) + 0.01
        assert int(np.argmin(gap)) >= last_index  # in order
        last_index = int(np.argmin(gap))


def test_the_robot_drives_a_route_along_its_heading_at_its_speed_and_turn_rate():
    r = Robot(RobotSpec(path=RobotPath(kind="waypoints", waypoints_m=ROUTE, radius_m=1.5,
                                       speed_mps=1.0, accel_mps2=0.8)), PadSpec())
    t, pos, vel, yaw, yaw_rate = sample(r, 16.0, dt=0.001)
    np.testing.assert_allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=2e-3)
    lateral = -np.sin(yaw) * vel[:, 0] + np.cos(yaw) * vel[:, 1]
    np.testing.assert_allclose(lateral, 0.0, atol=1e-9)
    turned = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * 0.001)])
    np.testing.assert_allclose(np.unwrap(yaw) - yaw[0], turned, atol=2e-3)
    assert np.abs(yaw_rate).max() == pytest.approx(1.0 / 1.5, rel=1e-6)  # speed / radius
    assert yaw.min() > -1e-9 and yaw.max() == pytest.approx(math.pi / 2)  # left, then right


@pytest.mark.parametrize("kind", ["line", "arc", "circle", "s_curve", "stop_and_go",
                                  "waypoints"])
def test_a_heading_turns_the_whole_path_about_the_start(kind):
    path = RobotPath(kind=kind, speed_mps=1.2, accel_mps2=1.0, radius_m=1.5,
                     waypoints_m=ROUTE if kind == "waypoints" else [])
    plain = Robot(RobotSpec(path=path), PadSpec())
    heading = 2.2
    turned = Robot(RobotSpec(path=path, heading_rad=heading), PadSpec())
    c, s = math.cos(heading), math.sin(heading)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for t in np.linspace(0.0, 12.0, 61):
        a, b = plain.state(t), turned.state(t)
        np.testing.assert_allclose(b.position, rotation @ a.position, atol=1e-12)
        np.testing.assert_allclose(b.velocity, rotation @ a.velocity, atol=1e-12)
        assert b.yaw == pytest.approx(a.yaw + heading) and b.yaw_rate == pytest.approx(
            a.yaw_rate)


def _paper_with(**dotted):
    return load_scenario("paper").with_overrides(**dotted)


@pytest.mark.parametrize("path, words", [
    ({"waypoints_m": []}, "at least one point"),
    ({"waypoints_m": [[0.0, 3.0]]}, "first point must lie ahead on +x"),
    ({"waypoints_m": [[3.0, 0.0], [0.0, 0.1]]}, "more than 170"),
    ({"waypoints_m": [[3.0, 0.0], [3.0, 1.0], [6.0, 1.0]], "radius_m": 2.0},
     "too short for its fillets"),
])
def test_a_route_that_cannot_be_driven_is_refused_naming_the_field(path, words):
    with pytest.raises(ScenarioError) as err:
        _paper_with(**{"robot.path": {"kind": "waypoints", "speed_mps": 1.0, **path}})
    message = str(err.value)
    assert "waypoints_m" in message and words in message and "\n" not in message


def test_a_heading_outside_a_turn_is_refused():
    with pytest.raises(ScenarioError, match="heading_rad"):
        _paper_with(**{"robot.heading_rad": 4.0})
