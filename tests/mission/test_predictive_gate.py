"""The predictive method at the mission level: a false tag detection fed through the ground
station is rejected by the innovation gate and moves neither the estimate nor the landing; the
paper's hold-last method, which has no gate, follows it."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line

PLANTED_AT_S = 6.0  # while tracking the moving pad (tag found at ~1.5 s, descent at ~8 s)
# 15 cm to the camera's right, in its frame: inside the mission's plausibility gate
# (mission.health.PlatformGate, 0.25 m margin), so only the Kalman filter's NIS gate can catch it.
PLANTED_SHIFT_M = np.array([0.15, 0.0, 0.0])


class PlantingWorld(KinematicWorld):
    """The kinematic world, with one false detection of the tag (a copy of a true one moved
    sideways, as a mismatched tag or a reflection gives) delivered once after PLANTED_AT_S."""

    planted = None

    def advance(self, until_t: float) -> Observations:
        obs = super().advance(until_t)
        if self.planted is None and obs.t >= PLANTED_AT_S and obs.detections:
            real = obs.detections[-1]
            fake = type(real)(real.t_capture + 1e-3, real.t_arrival, real.tag_id,
                              real.position_m + PLANTED_SHIFT_M, real.rotation, real.corners_px)
            self.planted = fake
            return Observations(obs.t, obs.mocap, [*obs.detections, fake], obs.link_ok)
        return obs


def fly_with_plant(method: str):
    scenario = load_scenario()
    world = PlantingWorld(scenario, start_line(scenario), robot_speed_mps=1.0)
    gs = GroundStation(scenario.ground_station, method)
    dt = 1.0 / scenario.mission.control_rate_hz
    t, rejected_at_plant, jump = 0.0, None, None
    while not gs.finished and t < 60.0:
        t += dt
        count_before = gs.log.rejected_detections
        world.send(gs.tick(world.advance(t)))
        if world.planted is not None and jump is None:
            rejected_at_plant = gs.log.rejected_detections - count_before
            truth = world.platform_position(t)
            jump = float(np.linalg.norm((gs.last_estimate.position - truth)[:2]))
    touchdown_errors = np.linalg.norm(world.touchdown_xy - gs.formation.slots, axis=1)
    return gs, rejected_at_plant, jump, touchdown_errors


@pytest.mark.parametrize("method", ["predictive"])
def test_gate_rejects_a_planted_false_detection_fed_through_the_ground_station(method):
    gs, rejected, error_at_plant, touchdown_errors = fly_with_plant(method)
    assert rejected is not None, "the planted detection was never delivered"
    # The tick that delivered it rejected exactly one detection (the planted one).
    assert rejected == 1
    # The estimate right after the plant stays on the true pad (within 2 cm), not 15 cm off.
    assert error_at_plant < 0.02
    assert gs.phase == Phase.LANDED
    assert touchdown_errors.max() < 0.045


def test_hold_last_follows_the_planted_detection():
    """The control: without the NIS gate the same false fix moves the paper's goal by ~15 cm."""
    gs, rejected, error_at_plant, _ = fly_with_plant("paper")
    assert rejected == 0
    assert error_at_plant > 0.1
