"""The mission's stated figures, each flown in the kinematic world (kinematic_world.py): the
search stand-off 1.2 m behind the pad, the motor cut 7 cm above it, the abort 2 m clear of
the robot, the floor at half the tracking height over the pad, and the platform gate's restart
after eight rejections in a row (docs/methods.md, docs/faults.md)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import HealthSpec, PlatformPrior, load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.health import PlatformGate
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line

PAD_Z_M = 0.70  # the paper pad's surface


def fly_trace(world: KinematicWorld, gs: GroundStation, max_t: float = 60.0,
              each_tick=None) -> list[tuple]:
    """Fly; per tick (t, phase, the positions the ground station flew on (N,3), its goals,
    the commanded positions, the cut mask after the tick)."""
    dt = 1.0 / gs.config.mission.control_rate_hz
    t, trace = 0.0, []
    while not gs.finished and t < max_t:
        t += dt
        command = gs.tick(world.advance(t))
        world.send(command)
        if gs.goals is not None:
            trace.append((t, gs.phase, gs.mocap.positions.copy(), gs.goals.copy(),
                          np.array(command.positions), gs.cut.copy()))
        if each_tick is not None:
            each_tick(t, gs, world)
    return trace


@pytest.fixture
def scenario():
    return load_scenario()


def test_a_search_after_a_loss_stands_off_1_2_m_behind_where_the_pad_was_last_seen(scenario):
    world = KinematicWorld(scenario, start_line(scenario), occluded=lambda t: t > 2.5)
    gs = GroundStation(scenario.ground_station, "paper")
    trace = fly_trace(world, gs, max_t=7.0)
    searching = [goals[gs.leader] for t, phase, _, goals, _, _ in trace
                 if phase == Phase.SEARCH and t > 2.5]
    assert len(searching) > 10  # the search after the hold
    pad = gs.last_estimate.position  # static robot: the last pose seen is where it is
    heading = gs.last_estimate.yaw
    behind = pad[:2] - searching[-1][:2]
    assert np.linalg.norm(behind) == pytest.approx(1.2, abs=1e-6)
    assert np.dot(behind, [np.cos(heading), np.sin(heading)]) == pytest.approx(1.2, abs=1e-6)
    assert searching[-1][2] == pytest.approx(pad[2] + 0.4, abs=1e-6)  # above the tracking height


class CameraSeesThePadAt(KinematicWorld):
    """The leader's camera puts the pad `bias_m` above (below) where it is, as its tag poses
    did in the last centimetres of software-in-the-loop descents (6-11 cm)."""

    def __init__(self, *args, bias_m: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.bias_m, self._seeing = bias_m, False

    def platform_position(self, t: float) -> np.ndarray:
        pad = super().platform_position(t)
        pad[2] += self.bias_m if self._seeing else 0.0
        return pad

    def _detect(self, t: float) -> None:
        self._seeing = True
        try:
            super()._detect(t)
        finally:
            self._seeing = False


@pytest.mark.parametrize("camera_bias_m", [0.0, 0.08, -0.08])
def test_each_drone_s_motors_are_cut_7_cm_above_the_pad(scenario, camera_bias_m):
    """7 cm above the pad's configured height, whatever height the camera gives it: 8 cm too
    high once cut the motors 15 cm up; 8 cm too low, the drones went down to the pad and no
    cut came (they rest on the real one with their motors running)."""
    world = CameraSeesThePadAt(scenario, start_line(scenario), bias_m=camera_bias_m)
    gs = GroundStation(scenario.ground_station, "paper")
    trace = fly_trace(world, gs)
    assert gs.phase == Phase.LANDED
    step_m = scenario.mission.descent_rate_mps / scenario.mission.control_rate_hz
    for i in range(gs.n):
        k = next(k for k, entry in enumerate(trace) if entry[5][i])  # the tick that cut it
        height = trace[k][2][i, 2] - PAD_Z_M
        above_before = trace[k - 1][2][i, 2] - PAD_Z_M
        assert height < 0.07 <= above_before + 1e-9, (i, height, above_before)
        assert height > 0.07 - 3 * step_m


def test_an_abort_flies_2_m_clear_away_from_the_robot_and_lands_there(scenario):
    scenario = scenario.with_overrides(**{"mission.time_limit_s": 4.0})
    world = KinematicWorld(scenario, start_line(scenario, distance_m=4.0))
    gs = GroundStation(scenario.ground_station, "paper")
    trace = fly_trace(world, gs)
    k = next(k for k, entry in enumerate(trace) if entry[1] == Phase.ABORT)
    at_abort = trace[k][2]
    away = gs.safe_spot[:, :2] - at_abort[:, :2]
    assert np.allclose(np.linalg.norm(away, axis=1), 2.0, atol=1e-9)
    to_robot = gs.last_estimate.position[:2] - at_abort[:, :2].mean(axis=0)
    assert np.all(away @ to_robot < 0)  # away from the robot, never towards it
    assert gs.phase == Phase.DONE and gs.cut.all()
    end = world.positions
    assert np.all(np.linalg.norm(end[:, :2] - gs.safe_spot[:, :2], axis=1)
                  < scenario.mission.abort_arrival_m + 0.05)
    assert np.all(end[:, 2] < 0.07 + 1e-9)  # cut on the floor, not on the pad


def test_the_ground_station_gives_its_planner_a_floor_at_half_the_tracking_height(scenario):
    """Over the pad (track, hold, search) the planner gets the floor 10 cm above the pad; while
    descending, none. What the planner does with a floor: tests/planning/test_floor.py."""
    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "paper")
    floors: dict = {}
    planner_step = gs.planner.step

    def step_seeing_the_floor(*args, floor_z=None, **kwargs):
        # the pad's height is the estimate's (within a few um of 0.70 m here): to the mm
        floors.setdefault(gs.phase, set()).add(None if floor_z is None else round(floor_z, 3))
        return planner_step(*args, floor_z=floor_z, **kwargs)

    gs.planner.step = step_seeing_the_floor
    fly_trace(world, gs)
    assert gs.phase == Phase.LANDED
    assert floors[Phase.TRACK] == {round(PAD_Z_M + 0.5 * 0.20, 3)}
    assert floors[Phase.SEARCH] == {round(PAD_Z_M + 0.5 * 0.20, 3)}
    assert floors[Phase.DESCEND] == {None}


def test_the_platform_gate_restarts_on_a_new_track_after_eight_rejections_in_a_row():
    gate = PlatformGate(HealthSpec(), PlatformPrior())
    dt = 1 / 30
    for k in range(10):  # a robot at 1 m/s along x
        assert gate.accept(k * dt, np.array([k * dt, 0.0, 0.7]), 0.0)
    # From now on the measurements say 3 m to the side: the robot cannot jump there.
    new_track = [((10 + k) * dt, np.array([(10 + k) * dt, 3.0, 0.7])) for k in range(12)]
    accepted = [gate.accept(t, p, 0.0) for t, p in new_track]
    assert accepted[:8] == [False] * 8
    assert all(accepted[8:])  # the ninth starts the gate on the new track, which it follows
    assert gate.rejected == 8
    # and a single jump on a track it accepts is rejected again
    assert not gate.accept(22 * dt, np.array([22 * dt, 0.0, 0.7]), 0.0)
