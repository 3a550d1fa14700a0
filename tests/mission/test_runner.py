"""The one flight loop (mission.runner): its schedule on a late real-time backend, the outcome
rules, and a ground station that cannot be handed the world."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import MocapFrame, Observations
from swarmhive.mission.phases import Phase
from swarmhive.mission.runner import decide_outcome, fly

SCENARIO = load_scenario()


def test_ground_station_refuses_a_whole_scenario():
    with pytest.raises(TypeError, match="GroundStationConfig"):
        GroundStation(SCENARIO, "paper")


class StallingBackend:
    """A real-time-like backend whose clock jumps 0.4 s once (a frozen process), with drones
    resting on the floor seen by motion capture at every call."""

    def __init__(self, stall_at_s: float = 1.0, stall_s: float = 0.4, end_s: float = 3.0):
        self.drone_names = [d.name for d in SCENARIO.drones]
        self.clock = 0.0
        self.stall_at_s, self.stall_s, self.end_s = stall_at_s, stall_s, end_s
        self.stalled = False
        self.advanced_to: list[float] = []
        self.closed = False
        self.rng = np.random.default_rng(0)  # motion capture noise: a frozen pose is a fault

    def now(self) -> float:
        return self.clock

    def advance(self, until_t: float) -> Observations:
        self.clock = max(self.clock, until_t)
        if not self.stalled and self.clock >= self.stall_at_s:
            self.stalled = True
            self.clock += self.stall_s  # the tick took 0.4 s
        self.advanced_to.append(until_t)
        n = len(self.drone_names)
        positions = np.column_stack([np.full(n, -3.0), np.arange(n) * 0.5, np.zeros(n)])
        positions += self.rng.normal(0.0, 0.0005, positions.shape)
        frame = MocapFrame(self.clock, positions, np.tile([0, 0, 0, 1.0], (n, 1)),
                           np.ones(n, bool))
        return Observations(self.clock, [frame], [], np.ones(n, bool))

    def send(self, command) -> None:
        if self.clock > self.end_s:
            raise KeyboardInterrupt  # ends the test flight: not an Exception, the loop passes it

    def close(self) -> None:
        self.closed = True


def test_a_late_tick_is_skipped_and_counted_not_fired_in_a_burst():
    backend = StallingBackend()
    gs = GroundStation(SCENARIO.ground_station, "paper")
    with pytest.raises(KeyboardInterrupt):
        fly(backend, gs)
    assert backend.closed  # closed even when the loop is interrupted
    asked = np.array(backend.advanced_to)
    steps = np.diff(asked)
    dt = 1.0 / SCENARIO.mission.control_rate_hz
    # One jump over the stall (its 20 missed ticks skipped at once), every other step one tick.
    assert np.count_nonzero(steps > 1.5 * dt) == 1
    assert 0.4 - 2 * dt <= steps.max() <= 0.4 + dt
    assert np.allclose(steps[steps <= 1.5 * dt], dt)


def test_overruns_are_in_the_record():
    class Ending(StallingBackend):
        def send(self, command) -> None:
            pass

    short = SCENARIO.with_overrides(**{"mission.time_limit_s": 2.0})
    result = fly(Ending(), GroundStation(short.ground_station, "paper"))
    dt = 1.0 / SCENARIO.mission.control_rate_hz
    # The stall's ticks but the latest, which runs late: no more are skipped.
    assert 0.4 / dt - 2 <= result.overruns <= 0.4 / dt
    record = result.record("paper", "paper", 0, 0.0)
    # Never airborne (the drones rest on the floor): the time-out aborts, and the abort's
    # touchdown cut ends the mission at once.
    assert record["tick_overruns"] == result.overruns and record["outcome"] == "aborted"
    assert record["exception"] is None
    assert all(d["landing_error_m"] is None for d in record["drones"])  # no truth: no scoring


@pytest.mark.parametrize(("phase", "landed", "crashed", "stop", "expected"), [
    (Phase.LANDED, [True, True, True], None, None, "landed"),
    (Phase.LANDED, [True, False, True], None, None, "crashed"),
    (Phase.LANDED, [True, True, True], [False, True, False], None, "crashed"),
    (Phase.DONE, [False, False, False], None, None, "aborted"),
    (Phase.TRACK, [False, False, False], None, "Ctrl-C", "aborted"),
    (Phase.TRACK, [False, False, False], None, None, "timeout"),
])
def test_outcome_rules(phase, landed, crashed, stop, expected):
    gs = GroundStation(SCENARIO.ground_station, "paper")
    gs.phase = phase
    crashed = None if crashed is None else np.array(crashed)
    assert decide_outcome(gs, np.array(landed), crashed, stop, None) == expected
    assert decide_outcome(gs, np.array(landed), crashed, stop, "ValueError: x") == "error"


def test_a_flight_whose_phases_end_landed_is_landed_without_truth():
    """The hardware path's old rule recorded such a flight as timeout: every drone cut by the
    ground station and resting on the pad (last mocap pose) is a landing."""
    from swarmhive.mission.runner import _resting_on_the_pad

    gs = GroundStation(SCENARIO.ground_station, "paper")
    gs.phase = Phase.LANDED
    gs.cut[:] = True
    on_pad = np.tile([0.0, 0.0, SCENARIO.pad.height_m + 0.02], (3, 1))
    landed = _resting_on_the_pad(gs, on_pad, stopped=False)
    assert landed.all() and decide_outcome(gs, landed, None, None, None) == "landed"
    hovering = on_pad + [0.0, 0.0, 0.5]
    assert not _resting_on_the_pad(gs, hovering, stopped=False).any()
    on_the_floor = on_pad * [1.0, 1.0, 0.0]  # fell off the pad
    assert not _resting_on_the_pad(gs, on_the_floor, stopped=False).any()


def _world_with_a_pad_for_the_leader_only():
    """A kinematic world whose cut drones drop instead of stopping where their motors were
    cut: the leader onto the pad, the followers, whose slots are past the edge of a pad
    narrower than the ground station was told, onto the floor."""
    from tests.mission.kinematic_world import KinematicWorld, start_line

    class World(KinematicWorld):
        def _step(self) -> None:
            super()._step()
            surface = np.zeros(self.n)
            surface[self.leader] = self.platform_position(self.t)[2]
            falling = self.landed & (self.positions[:, 2] > surface)
            self.fall_mps[falling] += 9.81 * self.dt
            self.positions[falling, 2] = np.maximum(
                surface[falling], self.positions[falling, 2] - self.fall_mps[falling] * self.dt)

    world = World(SCENARIO, start_line(SCENARIO))
    world.fall_mps = np.zeros(world.n)
    return world


@pytest.mark.parametrize(("settle_s", "repeat_s", "expected"),
                         [(0.5, 0.0, "crashed"), (0.0, 0.0, "landed"), (0.0, 0.5, "crashed")])
def test_without_truth_landed_is_where_the_cut_drones_came_to_rest(settle_s, repeat_s, expected):
    """Motors are cut touchdown_height_m (7 cm) over the pad, within its height tolerance
    (10 cm): judged from the pose at the cut, drones that then fell off the pad landed. The
    settle's frames show where they came to rest: the followers on the floor; so do the
    frames of the ticks that re-send the cut (mission.cut_repeat_s) before the loop ends."""
    world = _world_with_a_pad_for_the_leader_only()
    config = SCENARIO.with_overrides(**{"mission.cut_repeat_s": repeat_s}).ground_station
    gs = GroundStation(config, "paper")
    result = fly(world, gs, settle_s=settle_s)
    assert gs.phase == Phase.LANDED, [c.reason for c in gs.log.phases]
    world.advance(world.t + 0.5)  # either way, the followers do come to rest on the floor
    assert np.allclose(world.positions[:, 2], [SCENARIO.pad.height_m, 0.0, 0.0])
    assert result.outcome == expected
    assert result.landed.tolist() == ([True] * 3 if expected == "landed" else [True, False, False])


def test_the_world_a_scenario_describes_does_not_change_what_its_ground_station_commands():
    """Two scenarios that differ only in their world (robot path and speed, wind, faults, mocap
    noise, the start) build equal ground-station configurations, and ground stations built
    from them command the same setpoints from the same observations."""
    from tests.mission.kinematic_world import KinematicWorld, start_line

    other = SCENARIO.with_overrides(**{
        "robot.path.kind": "circle", "robot.path.speed_mps": 1.5, "wind.mean_mps": [3.0, 0, 0],
        "faults.mocap_dropout_prob": 0.3, "mocap.position_noise_m": 0.01,
        "start.distance_behind_m": [4.5, 5.0]})
    assert other.ground_station == SCENARIO.ground_station
    world = KinematicWorld(SCENARIO, start_line(SCENARIO), robot_speed_mps=0.5)
    first = GroundStation(SCENARIO.ground_station, "predictive")
    second = GroundStation(other.ground_station, "predictive")
    dt = 1.0 / SCENARIO.mission.control_rate_hz
    for k in range(1, 400):
        obs = world.advance(k * dt)
        a, b = first.tick(obs), second.tick(obs)
        world.send(a)
        for x, y in zip((a.modes, a.positions, a.velocities, a.yaws),
                        (b.modes, b.positions, b.velocities, b.yaws), strict=True):
            np.testing.assert_array_equal(x, y)
    assert Phase.TRACK in [p.phase for p in first.log.phases]  # it flew to the pad
