"""A robot that drives off while the swarm descends onto it (MethodSpec.climb_on_manoeuvre_m,
descend_from_track_height_m): the fixes show the drive-off before any motor is cut, the swarm
climbs back to tracking height, and a new descent begins only from there."""

from __future__ import annotations

import numpy as np

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line

DRIVE_OFF_MPS2 = 2.5  # the declared platform.max_brake_mps2, here as the drive-off


class _DriveOffWorld(KinematicWorld):
    """A pad that stands at the origin until `drive_off_at` (set by the test once the descent
    has begun), then accelerates along +x at DRIVE_OFF_MPS2 to 1.5 m/s; with `hop_m`, it
    brakes at the same rate to stand again that far on (a nudge forward)."""

    drive_off_at = np.inf
    hop_m = np.inf

    def platform_position(self, t: float) -> np.ndarray:
        a, top = DRIVE_OFF_MPS2, 1.5
        dt = max(t - self.drive_off_at, 0.0)
        if self.hop_m < top**2 / a:  # a triangle: accelerate half way, brake the rest
            half = np.sqrt(self.hop_m / a)
            x = (0.5 * a * dt**2 if dt <= half else
                 self.hop_m - 0.5 * a * max(2 * half - dt, 0.0)**2)
        else:
            ramp = top / a
            x = 0.5 * a * min(dt, ramp)**2 + top * max(dt - ramp, 0.0)
        return np.array([x, 0.0, self.scenario.pad.height_m])

    def _step(self) -> None:
        x0 = self.platform_position(self.t)[0]
        super()._step()
        # Cut drones ride the pad (the base world moves them at the constant robot speed).
        self.positions[self.landed, 0] += self.platform_position(self.t)[0] - x0


def _fly(method: str, update: dict, drive_off_after_s: float = 0.1, hop_m: float = np.inf,
         max_t: float = 25.0, estimator_update: dict | None = None):
    """Fly `method` (with `update`) onto the standing pad; the pad drives off this long after
    the first descent begins. Returns the ground station, the world, the time of the drive-off
    and the live drones' heights above the pad at each later descent's start."""
    scenario = load_scenario()
    spec = scenario.methods[method].model_copy(update=update)
    estimator = scenario.estimator.model_copy(update=estimator_update or {})
    scenario = scenario.model_copy(update={"methods": {**scenario.methods, "t": spec},
                                           "estimator": estimator})
    world = _DriveOffWorld(scenario, start_line(scenario, distance_m=2.0))
    world.hop_m = hop_m
    gs = GroundStation(scenario.ground_station, "t")
    dt = 1.0 / scenario.mission.control_rate_hz
    t, starts = 0.0, []
    while not gs.finished and t < max_t:
        t += dt
        before = gs.phase
        world.send(gs.tick(world.advance(t)))
        if gs.phase == Phase.DESCEND and before != Phase.DESCEND:
            if np.isinf(world.drive_off_at):
                world.drive_off_at = t + drive_off_after_s
            else:
                starts.append(world.positions[:, 2] - world.platform_position(t)[2])
    return gs, world, starts


def test_a_drive_off_during_the_descent_climbs_the_swarm_back_before_any_cut():
    gs, world, starts = _fly("imm", {})
    reasons = [p.reason for p in gs.log.phases]
    climbs = [p for p in gs.log.phases if p.reason.startswith("platform manoeuvring")]
    assert climbs, reasons
    first_cut = min(gs.log.cut_times.values(), default=np.inf)
    assert climbs[0].t < first_cut
    # Back at tracking height before the next descent: one begun low reaches the cut before
    # a fix can show the robot's next manoeuvre.
    track = gs.config.mission.track_height_above_pad_m
    assert starts and all(np.all(h >= track - 0.03) for h in starts)


def test_without_the_check_the_swarm_lands_behind_the_pad_that_drove_off():
    gs, world, _ = _fly("imm", {"climb_on_manoeuvre_m": None})
    assert not any(p.reason.startswith("platform manoeuvring") for p in gs.log.phases)
    assert gs.phase == Phase.LANDED
    assert np.max(np.linalg.norm(world.touchdown_xy - gs.formation.slots, axis=1)) > 0.15


def test_a_climb_back_re_descends_low_without_the_track_height_condition():
    # A nudge of 8 cm: the swarm, dragged along, is within the landing threshold again at
    # once, still low. (The look back before a descent, steady_before_descent_s, would also
    # hold it until the nudge is half a second old: off here, to show the height condition.)
    gs, _, starts = _fly("imm", {"descend_from_track_height_m": None,
                                 "steady_before_descent_s": None}, hop_m=0.08)
    track = gs.config.mission.track_height_above_pad_m
    assert any(p.reason.startswith("platform manoeuvring") for p in gs.log.phases)
    assert starts and np.min(starts[0]) < track - 0.05
    gs, _, starts = _fly("imm", {}, hop_m=0.08)
    assert any(p.reason.startswith("platform manoeuvring") for p in gs.log.phases)
    assert starts and all(np.all(h >= track - 0.03) for h in starts)


def test_a_standing_pad_is_landed_on_without_a_climb_back():
    gs, world, _ = _fly("predictive", {}, drive_off_after_s=np.inf)
    assert gs.phase == Phase.LANDED
    assert not any(p.reason.startswith("platform manoeuvring") for p in gs.log.phases)
    assert np.max(np.linalg.norm(world.touchdown_xy - gs.formation.slots, axis=1)) < 0.05


def test_fixes_the_filter_s_innovation_gate_refuses_still_show_the_drive_off():
    # A tight gate (NIS 1: fixes about 1.5 cm off the prediction refused) refuses the drive-off's
    # first fixes; the check reads them all the same and climbs back before any cut.
    gs, _, _ = _fly("predictive", {}, estimator_update={"gate_nis_position": 1.0})
    climbs = [p for p in gs.log.phases if p.reason.startswith("platform manoeuvring")]
    assert gs.log.rejected_detections > 0
    assert climbs and climbs[0].t < min(gs.log.cut_times.values(), default=np.inf)
