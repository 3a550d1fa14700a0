"""The ground station's recovery from a follower's radio loss, in the kinematic world.

A deaf drone's watchdog holds it at its last position setpoint at rest (sim.backend,
mission.health.LINK_HOLD_S); the ground station holds every other drone the same way until the
link returns or the deaf drone is retired, so the swarm brakes together and keeps its shape."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line

LOSS_START_S, LOSS_S, DEAF = 4.0, 0.6, 2


class DeafFollowerWorld(KinematicWorld):
    """The kinematic world with follower DEAF's radio down in [LOSS_START_S, +LOSS_S): it hears
    nothing then and holds its last position setpoint at rest (its watchdog)."""

    def link_ok(self, t: float) -> np.ndarray:
        ok = np.ones(self.n, dtype=bool)
        ok[DEAF] = not LOSS_START_S <= t < LOSS_START_S + LOSS_S
        return ok

    def send(self, command: SwarmCommand) -> None:
        if self.setpoint is not None and not self.link_ok(self.t)[DEAF]:
            fields = [np.array(a, copy=True) for a in (command.modes, command.positions,
                      command.velocities, command.accelerations)]
            held = (self.setpoint.modes, self.setpoint.positions, self.setpoint.velocities * 0,
                    self.setpoint.accelerations * 0)
            for new, old in zip(fields, held, strict=True):
                new[DEAF] = old[DEAF]
            command = SwarmCommand(command.t, *fields, command.yaws)
        super().send(command)

    def advance(self, until_t: float) -> Observations:
        obs = super().advance(until_t)
        return Observations(obs.t, obs.mocap, obs.detections, self.link_ok(obs.t))


def test_swarm_holds_at_rest_while_a_follower_is_deaf_then_lands():
    scenario = load_scenario()
    world = DeafFollowerWorld(scenario, start_line(scenario), robot_speed_mps=0.5)
    gs = GroundStation(scenario, "paper")
    dt = 1.0 / scenario.mission.control_rate_hz
    t, during, after, closest = 0.0, [], [], np.inf
    while not gs.finished and t < 60.0:
        t += dt
        obs = world.advance(t)
        command = gs.tick(obs)
        world.send(command)
        if not obs.link_ok.all():
            during.append(command)
        elif LOSS_START_S + LOSS_S + 0.3 <= t < LOSS_START_S + LOSS_S + 0.6:
            after.append(command)
        gaps = np.linalg.norm(world.positions[:, None] - world.positions[None], axis=2)
        closest = min(closest, gaps[np.triu_indices(gs.n, 1)].min())
    assert gs.phase == Phase.LANDED and not gs.health.retired.any()
    assert len(during) == round(LOSS_S / dt)
    # While it is deaf, every drone is held: zero velocity and acceleration, fixed positions.
    assert max(np.abs(c.velocities).max() for c in during) == 0.0
    assert max(np.abs(c.accelerations).max() for c in during) == 0.0
    held = during[0].positions
    assert max(np.abs(c.positions - held).max() for c in during) < 1e-9
    # Once it hears again the swarm tracks the moving pad again (0.5 m/s).
    assert np.median([c.velocities[:, 0].mean() for c in after]) > 0.2
    # Point drones, no physics: the formation's own spacing is the floor (slots 0.29 m apart).
    assert closest > 0.2
    assert np.all(np.linalg.norm(world.touchdown_xy - gs.formation.slots, axis=1) < 0.15)


def test_hold_ends_when_the_deaf_drone_is_retired():
    """A loss past LINK_FAILSAFE_S retires the drone; the others are planned again at once."""
    from swarmhive.mission.health import LINK_FAILSAFE_S, SwarmHealth

    health = SwarmHealth(3, stale_s=0.3)
    cut = np.zeros(3, dtype=bool)
    link = np.array([True, True, False])
    seen = np.zeros(3)
    health.update(0.0, seen, np.zeros((3, 3)), link, ~cut)
    assert not health.plannable(cut).any()
    newly = health.update(LINK_FAILSAFE_S, seen + LINK_FAILSAFE_S, np.zeros((3, 3)), link, ~cut)
    assert newly == [2] and health.retirements[2].reason == "radio link lost"
    cut[newly] = True
    assert list(health.plannable(cut)) == [True, True, False]


def test_retired_drone_over_a_moving_pad_hovers_until_the_robot_has_passed():
    """Landing blind in place over a pad moving at 0.5 m/s put the drone on the rim (it tipped
    over): it holds its height until the robot's disc has left its spot, then descends."""
    from swarmhive.mission.health import BLIND_PASS_MARGIN_S, SwarmHealth

    keep_out = 0.8
    health = SwarmHealth(3, stale_s=0.3, keep_out_m=keep_out, pad_safe_m=0.2)
    seen = np.array([1.0, 1.0, 0.0])  # drone 2's mocap went stale
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.1, -0.3, 1.0]])
    pad, velocity = np.array([0.0, 0.0]), np.array([0.5, 0.0])
    assert health.update(1.0, seen, positions, None, np.ones(3, bool), pad, velocity) == [2]
    retirement = health.retirements[2]
    # |(0.1, -0.3) - (0.5 t, 0)| = 0.8 when the robot has gone on: t = 1.68 s.
    passed = (0.1 + np.sqrt(keep_out**2 - 0.3**2)) / 0.5
    assert retirement.move_s == pytest.approx(passed + BLIND_PASS_MARGIN_S, abs=1e-6)
    assert np.allclose(retirement.spot, positions[2, :2])  # in place: no sideways move
    hovering = health.believed_positions(1.0 + passed, positions)[2]
    assert hovering == pytest.approx(positions[2], abs=1e-9)
    # The robot's disc, carried on, is clear of the spot when the descent starts.
    start_s = 1.0 + retirement.move_s
    assert np.hypot(*(positions[2, :2] - (pad + velocity * (start_s - 1.0)))) > keep_out
    assert health.believed_positions(start_s + 1.0, positions)[2, 2] == pytest.approx(0.7)


def test_retired_drone_over_a_static_pad_lands_in_place_at_once():
    from swarmhive.mission.health import SwarmHealth

    health = SwarmHealth(3, stale_s=0.3, keep_out_m=0.8, pad_safe_m=0.2)
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.1, -0.1, 1.0]])
    health.update(1.0, np.array([1.0, 1.0, 0.0]), positions, None, np.ones(3, bool),
                  np.zeros(2), np.zeros(2))
    assert health.retirements[2].move_s == 0.0
