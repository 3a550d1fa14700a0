"""Keeping the tag in the leader's view (mission.tag_view, MethodSpec.keep_tag_in_view): the
view geometry against the renderer's camera, the least braking reach, and a ground station
whose robot brakes out of sight while the filter still predicts it driving on."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from swarmhive.mission.tag_view import TagView, braking_reach_m
from swarmhive.sim.render import FrameRenderer
from swarmhive.vision.camera import Camera
from tests.mission.kinematic_world import KinematicWorld, start_line


def test_braking_reach_is_the_distance_to_a_standstill_and_no_more():
    assert braking_reach_m(1.5, 0.1, 2.5) == pytest.approx(0.15 - 0.0125)
    assert braking_reach_m(1.5, 0.6, 2.5) == pytest.approx(0.45)
    assert braking_reach_m(1.5, 5.0, 2.5) == pytest.approx(0.45)  # stopped, stays stopped
    assert braking_reach_m(-1.0, 1.0, 2.5) == 0.0
    assert braking_reach_m(1.0, -1.0, 2.5) == 0.0


@pytest.mark.parametrize("height_m", [0.12, 0.20, 0.50])
def test_at_the_least_distance_the_tag_s_lower_edge_is_the_margin_inside_the_frame(height_m):
    # The renderer's own camera (mount, pitch, pinhole) and tag: a level leader whose camera
    # is min_distance_m behind the tag sees the tag's outer lower edge (black square plus its
    # one-cell white border) `margin` above the frame's bottom row.
    scenario = load_scenario()
    margin_deg = 2.0
    view = TagView.from_config(scenario.ground_station, margin_deg)
    distance = view.min_distance_m(height_m)
    renderer, camera = FrameRenderer(scenario), Camera.from_spec(scenario.camera)
    pad = np.array([0.0, 0.0, scenario.pad.height_m])
    leader = pad + [view.tag_ahead_m - distance - view.camera_ahead_m, 0.0, height_m]
    outer_half = 0.5 * scenario.tag.size_m * 10 / 8
    # Tag frame: +z out of its face, x and y in its plane (vision.tags); the lower edge's
    # centre is the point of the outer border farthest down in the image.
    edge = np.array([[x, y, 0.0] for x in (-outer_half, outer_half)
                     for y in (-outer_half, outer_half)])
    rows = camera.project(renderer.tag_corners_cam(leader, [0, 0, 0, 1], pad, 0.0, edge))[:, 1]
    bottom_row = camera.cy + camera.fy * np.tan(np.radians(scenario.camera.vfov_deg / 2
                                                           - margin_deg))
    assert rows.max() == pytest.approx(bottom_row, abs=2.0)


def test_a_camera_pitched_below_the_frame_asks_for_the_largest_stand_off():
    scenario = load_scenario()
    view = TagView.from_config(scenario.ground_station, 0.0)
    assert view.min_distance_m(-1.0) == 0.0  # below the tag's foot: nothing to keep out of
    steep = TagView(-0.1, 0.0, 0.0, 0.48, 0.0, 1.2)
    assert steep.min_distance_m(0.2) == 1.2


class _BrakingWorld(KinematicWorld):
    """The robot drives at `speed` and brakes at `brake` m/s^2 from `brake_at_s` to a stop;
    the camera sees nothing from the brake on (the worst case: no fix shows the brake)."""

    def __init__(self, scenario, brake_at_s: float, brake: float, speed: float):
        super().__init__(scenario, start_line(scenario, distance_m=1.0), robot_speed_mps=speed,
                         occluded=lambda t: t >= brake_at_s)
        self.brake_at_s, self.brake = brake_at_s, brake

    def platform_position(self, t: float) -> np.ndarray:
        v, tb = self.speed, self.brake_at_s
        dt = min(max(t - tb, 0.0), v / self.brake)
        x = v * min(t, tb) + v * dt - 0.5 * self.brake * dt * dt
        return np.array([x, 0.0, self.scenario.pad.height_m])


def _leader_past_the_view(keep_tag_in_view: bool) -> tuple[float, float, float]:
    """Fly the predictive method behind a robot that brakes unseen; the largest distance (m)
    by which the leader's goal, while tracking, put its camera nearer the braking tag than a
    level camera at the leader's height still sees it from, and the largest move of the
    goals, and the fastest the leader's goal moved forward once a robot braking at the declared
    2.5 m/s^2 would have stopped. (The leader overshoots its goal by its lag and comes back.)"""
    scenario = load_scenario()
    method = scenario.methods["predictive"].model_copy(
        update={"keep_tag_in_view": keep_tag_in_view})
    scenario = scenario.model_copy(update={"methods": {**scenario.methods, "t": method}})
    brake_at = 9.0  # the swarm has just closed up on its slots, tracking
    world = _BrakingWorld(scenario, brake_at_s=brake_at, brake=2.5, speed=1.5)
    gs = GroundStation(scenario.ground_station, "t")
    view = TagView.from_config(scenario.ground_station, method.tag_view_margin_deg)
    dt = 1.0 / scenario.mission.control_rate_hz
    t, worst, shifted, creep = 0.0, -np.inf, 0.0, 0.0
    while t < brake_at + 0.9:  # the tag is lost after mission.tag_lost_timeout_s (1 s)
        t += dt
        world.send(gs.tick(world.advance(t)))
        if t < brake_at:
            continue
        assert gs.phase == Phase.TRACK  # still tracking on the prediction: the case under test
        pad = world.platform_position(t)
        height = world.positions[gs.leader, 2] - pad[2]
        camera_x = gs.goals[gs.leader, 0] + view.camera_ahead_m
        worst = max(worst, camera_x - (pad[0] + view.tag_ahead_m - view.min_distance_m(height)))
        shifted = max(shifted, gs.tag_view_shift_m)
        if t > brake_at + 1.5 / 2.5 + 0.05:
            creep = max(creep, float(gs._slot_velocities[gs.leader, 0]))
    return worst, shifted, creep


def test_a_robot_braking_unseen_does_not_draw_the_leader_over_its_tag():
    # The Kalman filter never sees the brake and predicts 1.5 m/s on for its 1 s: without the
    # bound the leader flies past the stopped tag (the stop-and-go failure); with it the goals
    # stop where the robot braking at the declared 2.5 m/s^2 would: the leader is sent back
    # behind the tag, where its camera finds it again.
    worst, shifted, creep = _leader_past_the_view(keep_tag_in_view=True)
    assert shifted > 0.3
    assert worst < 0.05
    # Held back, the goals do not carry the filter's 1.5 m/s as feed-forward either: the
    # planner would fly the leader that far ahead of them (v / gain).
    assert creep < 0.05
    worst_without, _, creep_without = _leader_past_the_view(keep_tag_in_view=False)
    assert worst_without > 0.5
    assert creep_without > 1.0


@pytest.mark.parametrize("scenario", ["paper", "fast"])
def test_a_leader_at_its_own_slot_is_never_held_back(scenario):
    # `fast` flies a level camera: from its slot the tag's lower edge is not the margin inside
    # the frame, so a stand-off of min_distance_m would hold the swarm behind its slots for
    # good (it then never descends: fast at 4.2 m/s tracked 60 s and aborted).
    config = load_scenario(scenario).ground_station
    view = TagView.from_config(config, 2.0)
    slot_to_tag = view.tag_ahead_m - view.camera_ahead_m  # the leader's slot is the pad centre
    for height in (0.1, 0.2, 0.4):
        assert view.goal_shift_m(0.0, view.tag_ahead_m, height, slot_to_tag) == 0.0
    # Carried past where the tag may be (a robot that stopped), the goals still come back:
    # to the stand-off where the slot allows one, else to keep the camera off the tag.
    ahead = 0.6  # the camera 0.18 m past the tag
    shift = view.goal_shift_m(ahead, view.tag_ahead_m, 0.2, slot_to_tag)
    stand_off = view.min_distance_m(0.2) if view.min_distance_m(0.2) <= slot_to_tag else 0.0
    assert shift == pytest.approx(ahead + view.camera_ahead_m - view.tag_ahead_m + stand_off)
    assert shift > 0.0
