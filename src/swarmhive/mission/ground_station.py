"""The ground-station controller: timestamped observations in, setpoints for every drone out.

Pure logic. It never reads a simulator's state: it knows the world only through
`Observations` (motion-capture frames, the leader's late tag detections) and acts only by
returning a `SwarmCommand`. The same object flies the simulator and the lab.

Each tick: fold in the observations (mocap history, tag detections converted to platform
measurements with the leader's pose at the frame's capture time, the estimator), step the phase
machine, compute every drone's goal (the leader's slot on the pad, the followers' slots from the
leader's goal and the formation only), and plan the setpoints with the APF.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from swarmhive.config import GroundStationConfig, MethodSpec
from swarmhive.estimation import (
    PlatformEstimate,
    PlatformEstimator,
    PlatformMeasurement,
    make_estimator,
)
from swarmhive.geometry import (
    camera_in_body,
    coordinated_turn_xy,
    rot_z,
    tilt_accelerations,
    wrap_angle,
    yaw_of,
)
from swarmhive.mission.formation_plan import FormationPlan
from swarmhive.mission.health import PlatformGate, SwarmHealth
from swarmhive.mission.interface import Mode, Observations, SwarmCommand, TagDetection
from swarmhive.mission.mocap_history import MocapHistory
from swarmhive.mission.phases import TERMINAL, Phase, PhaseChange
from swarmhive.mission.recent_motion import RecentMotion
from swarmhive.mission.search_pattern import SpiralSearch
from swarmhive.mission.tag_view import TagView, braking_reach_m
from swarmhive.planning import ApfPlanner
from swarmhive.vision import Camera, corner_residual_px, platform_from_detection

_GRAVITY_MPS2 = 9.81  # a cut drone's fall onto the pad


def _norm2(x: float, y: float) -> float:
    """A row's norm as np.linalg.norm(..., axis=1) computes it for rows of two (the products
    summed by add.reduce, x^2 + y^2, a correctly rounded square root), on floats."""
    return math.sqrt(x * x + y * y)


@dataclass
class MissionLog:
    """What happened, for the trial record and the flight log."""

    phases: list[PhaseChange] = field(default_factory=list)
    measurements: list[PlatformMeasurement] = field(default_factory=list)
    rejected_detections: int = 0
    retries: int = 0
    cut_times: dict[int, float] = field(default_factory=dict)


class GroundStation:
    """One landing mission. Call `tick(observations)` at the control rate.

    Built from a `GroundStationConfig` only (`Scenario.ground_station`): what a real ground
    station is configured with, never the world it is tested in."""

    def __init__(self, config: GroundStationConfig, method: str):
        if not isinstance(config, GroundStationConfig):
            raise TypeError(f"GroundStation takes a GroundStationConfig (Scenario.ground_station)"
                            f", not a {type(config).__name__}")
        if method not in config.methods:
            raise ValueError(f"unknown method {method!r}; known: {sorted(config.methods)}")
        self.config = config
        self.method_name = method
        self.method: MethodSpec = config.methods[method]
        self.n = len(config.drones)
        self.leader = config.leader_index
        leader_vehicle = config.vehicles[config.drones[self.leader].vehicle]
        self.camera_pose = camera_in_body(np.deg2rad(config.camera.pitch_down_deg),
                                          np.asarray(leader_vehicle.camera_mount_m))
        # The camera's model, for the decoded quads' fit to the tag's square: only the
        # estimators with a heading noise model weigh a fix by it.
        self.camera = (Camera.from_spec(config.camera)
                       if self.method.estimator != "hold_last"
                       and config.estimator.yaw_std_per_corner_residual_rad_px > 0 else None)
        self.radii = np.array(config.body_radii_m)
        self.formation = FormationPlan(config, self.radii)
        weights = None
        if self.method.leader_yield_weight < 1.0:
            weights = np.ones(self.n)
            weights[self.leader] = self.method.leader_yield_weight
        self.planner = ApfPlanner(config.planner, self.radii, yield_weights=weights,
                                   lag_margin=self.method.tracking_lag_margin,
                                   lag_deadband_m=self.method.tracking_lag_deadband_m,
                                   lag_yield_floor=self.method.tracking_lag_yield_floor,
                                   lag_steady_s=self.method.tracking_lag_steady_s)
        self.estimator = make_estimator(
            self.method.estimator, config.estimator,
            finite_difference_velocity=self.method.goal_velocity == "finite_difference",
            imm=self.method.imm, platform_brake_mps2=config.platform.max_brake_mps2)
        self.mocap = MocapHistory(self.n)
        self.log = MissionLog()
        # Drones that cannot be flown any more, and the tag's plausibility (mission.health).
        health = config.health
        self.health = SwarmHealth(self.n, health, keep_out_m=health.blind_keep_out_margin_m
                                  + max(config.platform.body_radius_m, config.pad.radius_m)
                                  + float(self.radii.max()),
                                  pad_safe_m=config.pad.radius_m - config.pad.edge_margin_m
                                  - float(self.radii.max()),
                                  surfaces_z=(config.pad.height_m,))
        self.platform_gate = PlatformGate(health, config.platform)
        self.phase = Phase.TAKEOFF
        self.phase_since = 0.0
        self.t_start: float | None = None
        self.cut = np.zeros(self.n, dtype=bool)  # motors off for good
        self.home: np.ndarray | None = None  # (N, 3) where each drone took off
        self.home_yaws: np.ndarray | None = None
        self._goals_xy: np.ndarray | None = None
        self.goals: np.ndarray | None = None
        self.hold_point: np.ndarray | None = None  # (N, 3) held while the tag is lost
        self.descent_start_z: np.ndarray | None = None
        # The spin (MethodSpec.search_pattern "spin"): the leader's yaw and the time when it
        # began, at the first search without an estimate; it turns on from there through the
        # search's retries.
        self._spin_from: tuple[float, float] | None = None
        # The spiral search (MethodSpec.search_pattern), built at the first search without an
        # estimate; its clock runs from then on, through the search's retries.
        self.spiral: SpiralSearch | None = None
        self._spiral_since = 0.0
        self.safe_spot: np.ndarray | None = None
        self.last_estimate: PlatformEstimate | None = None
        # (N, 3) the slots' velocities at the last TRACK goals
        self._slot_velocities: np.ndarray | None = None
        # _measured_velocities of this tick (t, value): asked by the planner, the approach's
        # spread and the settle check.
        self._velocities_memo: tuple[float, np.ndarray | None] | None = None
        self._last_t: float | None = None
        self._command: SwarmCommand | None = None
        # Capture time of the newest accepted detection the decoder saw (not flow-carried): a
        # descent starts only on one this fresh (mission.descent_fix_max_age_s).
        self.last_decoded_fix_t = -np.inf
        # The newest accepted fix, and the leader camera's view of the tag (keep_tag_in_view).
        self.last_fix: PlatformMeasurement | None = None
        self.tag_view = (TagView.from_config(config, self.method.tag_view_margin_deg)
                         if self.method.keep_tag_in_view else None)
        self.tag_view_shift_m = 0.0  # this tick's move of the goals back along the heading
        # The estimator as it stood when the descent began, and the run of this descent's
        # fixes it does not explain (MethodSpec.climb_on_manoeuvre_m).
        self._descent_reference: PlatformEstimator | None = None
        self._unexplained_fixes = 0
        # The platform's last moments against the estimate's foresight (a descent's start).
        window = self.method.steady_before_descent_s
        self.recent_motion = (None if window is None else RecentMotion(
            window, self.method.steady_limit_m, self.method.manoeuvre_fixes))
        # Retries spent since the track last held (MethodSpec.retries_back_after_track_s).
        self._retries_spent = 0
        # This tick's decoded fixes the platform gate let through, whether or not the
        # estimator took them: its innovation gate refuses the first fixes of a drive-off.
        self.plausible_fixes: list[PlatformMeasurement] = []
        # This tick's detections, each with the measurement it gave (None: rejected).
        self.ingested: list[tuple[TagDetection, PlatformMeasurement | None]] = []

    # --- observations ----------------------------------------------------------------------

    def _ingest(self, obs: Observations) -> None:
        self._velocities_memo = None  # the history changes
        for frame in obs.mocap:
            self.mocap.add(self.health.screen(frame, ~self.cut))
        self.ingested = []
        self.plausible_fixes = []
        for det in obs.detections:
            self.ingested.append((det, self._measure(det)))

    def _measure(self, det: TagDetection) -> PlatformMeasurement | None:
        """The platform measurement a detection gives, or None when it is rejected (another
        tag, no leader pose at its capture time, implausible, or refused by the estimator)."""
        if det.tag_id != self.config.tag.tag_id:
            self.log.rejected_detections += 1
            return None
        leader_pose = self.mocap.pose_at(self.leader, det.t_capture)
        if leader_pose is None:
            self.log.rejected_detections += 1
            return None
        position, yaw = platform_from_detection(
            det.position_m, det.rotation, leader_pose[0], leader_pose[1],
            self.camera_pose, self.config.tag)
        # The range sets the fix's noise in the Kalman filter (pose error grows with it), and
        # a decoded quad's fit to the tag's square its heading's (a flow-carried outline is
        # the last detection's moved rigidly: its fit says nothing new).
        residual = None if det.predicted or self.camera is None else corner_residual_px(
            self.camera, self.config.tag.size_m, det.corners_px, det.rotation, det.position_m)
        measurement = PlatformMeasurement(
            det.t_capture, position, yaw, det.predicted,
            range_m=float(np.linalg.norm(det.position_m)),
            tag_offset_xy=self.config.tag.position_m[:2], corner_residual_px=residual)
        plausible = self.platform_gate.accept(det.t_capture, position, yaw)
        if plausible and not det.predicted:
            self.plausible_fixes.append(measurement)
        if plausible and self.estimator.update(measurement):
            self.log.measurements.append(measurement)
            if self.last_fix is None or measurement.t_capture >= self.last_fix.t_capture:
                self.last_fix = measurement
            if not det.predicted:
                self.last_decoded_fix_t = max(self.last_decoded_fix_t, det.t_capture)
            return measurement
        self.log.rejected_detections += 1
        return None

    # --- phase machine ---------------------------------------------------------------------

    def _enter(self, t: float, phase: Phase, reason: str) -> None:
        if phase == self.phase:
            return
        self.phase = phase
        self.phase_since = t
        self.log.phases.append(PhaseChange(t, phase, reason))

    def _tag_fresh(self, estimate: PlatformEstimate | None, t: float) -> bool:
        timeout = self.config.mission.tag_lost_timeout_s
        return estimate is not None and estimate.valid and estimate.age_s <= timeout

    def _update_phase(self, t: float, positions: np.ndarray,
                      estimate: PlatformEstimate | None) -> None:
        mission = self.config.mission
        if self.phase in TERMINAL:
            return
        assert self.t_start is not None and self.home is not None  # set by tick() first
        if self.phase != Phase.ABORT and t - self.t_start > mission.time_limit_s:
            self._enter(t, Phase.ABORT, "time-out")
        if self.phase == Phase.TAKEOFF:
            if np.all(positions[:, 2] >= self.home[:, 2] + 0.9 * mission.takeoff_height_m):
                self._enter(t, Phase.SEARCH, "airborne")
        elif self.phase == Phase.SEARCH:
            if self._tag_fresh(estimate, t) and self._found_in_search():
                self._enter(t, Phase.TRACK, "tag found")
            elif t - self.phase_since > mission.search_timeout_s:
                self._retry_or_abort(t, "search timed out")
        elif self.phase == Phase.TRACK:
            back_after = self.method.retries_back_after_track_s
            if back_after is not None and t - self.phase_since >= back_after:
                self._retries_spent = 0
            if not self._tag_fresh(estimate, t):
                self._lose_tag(t, positions)
            elif (self._within(positions, mission.landing_threshold_m)
                  and self._confident(estimate, 1.0, t, positions)
                  and self._settled(t, positions)
                  and self._at_track_height(positions)
                  and t - self.last_decoded_fix_t <= mission.descent_fix_max_age_s
                  and (self.recent_motion is None or self.recent_motion.steady(t))):
                self._begin_descent(t, positions)
        elif self.phase == Phase.DESCEND:
            above_pad = positions[:, 2] - self._pad_z
            live = ~self.cut
            committed = (bool(np.all(above_pad[live] < mission.commit_height_m))
                         if live.any() else True)
            if not committed and not self._tag_fresh(estimate, t):
                self._lose_tag(t, positions)
            elif (not committed and self.method.fresh_fix_until_commit
                  and t - self.last_decoded_fix_t > mission.descent_fix_max_age_s):
                self._enter(t, Phase.TRACK, "no fresh fix before the commit: climbing back")
            elif not self.cut.any() and self._manoeuvred():
                self._enter(t, Phase.TRACK, "platform manoeuvring: climbing back")
            elif not committed and not self._within(positions, mission.abort_threshold_m):
                self._enter(t, Phase.TRACK, "swarm out of threshold: climbing back")
            elif not committed and not self._confident(estimate, mission.unsure_factor, t,
                                                       positions):
                self._enter(t, Phase.TRACK, "platform estimate too uncertain: climbing back")
            elif self.cut.all():
                self._enter(t, Phase.LANDED, "all motors off on the pad")
        elif self.phase == Phase.HOLD:
            if t - self.phase_since > mission.tag_lost_timeout_s:
                self.hold_point = None
                self._enter(t, Phase.SEARCH, "searching again")
        elif self.phase == Phase.ABORT:
            if self.cut.all():
                self._enter(t, Phase.DONE, "safe landing away from the robot")

    def _begin_descent(self, t: float, positions: np.ndarray) -> None:
        self.descent_start_z = positions[:, 2].copy()
        if self.method.climb_on_manoeuvre_m is not None:
            self._descent_reference = copy.deepcopy(self.estimator)
            self._unexplained_fixes = 0
        self._enter(t, Phase.DESCEND, "swarm within landing threshold")

    def _manoeuvred(self) -> bool:
        """Whether this tick's decoded fixes, and the ones before them in this descent, show the
        robot leaving the motion the descent was begun on: `MethodSpec.manoeuvre_fixes` in a
        row farther than `climb_on_manoeuvre_m` from where the estimator, as it stood at the
        descent's start, predicts the pad at their capture times (fixes its innovation gate
        refused too: the first ones of a drive-off are). The filter itself would
        take a few tenths of a second to follow a drive-off (the Kalman filter's constant
        velocity explains it as noise at first, the IMM weighs the modes over several fixes),
        about the time left before the cut; the fixes show it as it happens."""
        limit = self.method.climb_on_manoeuvre_m
        reference = self._descent_reference
        if limit is None or reference is None:
            return False
        start = reference.newest_time()
        for measurement in self.plausible_fixes:
            if measurement.t_capture <= start:
                continue
            expected = reference.estimate(measurement.t_capture).position[:2]
            off = float(np.linalg.norm(measurement.position[:2] - expected))
            self._unexplained_fixes = self._unexplained_fixes + 1 if off > limit else 0
        return self._unexplained_fixes >= self.method.manoeuvre_fixes

    def _found_in_search(self) -> bool:
        """Whether the search has seen the tag itself: with the method's `found_needs_new_fix`,
        a fix captured since the search began (always true without)."""
        if not self.method.found_needs_new_fix:
            return True
        return self.last_fix is not None and self.last_fix.t_capture >= self.phase_since

    def _lose_tag(self, t: float, positions: np.ndarray) -> None:
        self.hold_point = positions.copy()
        self.hold_point[:, 2] = (np.maximum(positions[:, 2], self._track_z())
                                 + self.config.mission.hold_climb_m)
        self._retry_or_abort(t, "tag lost", next_phase=Phase.HOLD)

    def _retry_or_abort(self, t: float, reason: str, next_phase: Phase = Phase.SEARCH) -> None:
        if self._retries_spent >= self.config.mission.max_search_retries:
            self._enter(t, Phase.ABORT, f"{reason}; retries exhausted")
            return
        self.log.retries += 1
        self._retries_spent += 1
        self.phase = Phase.HOLD if next_phase == Phase.HOLD else Phase.SEARCH
        self.phase_since = t
        self.log.phases.append(PhaseChange(t, self.phase, reason))

    def _within(self, positions: np.ndarray, threshold: float) -> bool:
        goals = self._goals_xy
        if goals is None:
            return False
        # On floats: np.linalg.norm's sum of two squares, for a few drones' rows.
        return all(_norm2(px - gx, py - gy) <= threshold
                   for cut, (px, py, _), (gx, gy) in zip(self.cut.tolist(), positions.tolist(),
                                                         goals.tolist(), strict=True)
                   if not cut)

    def _at_track_height(self, positions: np.ndarray) -> bool:
        """Every live drone within the method's `descend_from_track_height_m` of the tracking
        height (always true without one)."""
        tolerance = self.method.descend_from_track_height_m
        if tolerance is None:
            return True
        heights = positions[~self.cut, 2]
        return bool(np.all(np.abs(heights - self._track_z()) <= tolerance))

    def _settled(self, t: float, positions: np.ndarray) -> bool:
        """Every live drone moves with its slot: |v_drone - v_slot| <= the method's
        `settle_speed_mps` (always true without one). Within the landing threshold is not enough
        on a curve: the swarm circles its moving, turning slots with an under-damped error (tens
        of cm/s relative) that a descent started then carries, growing, into the touchdown.
        Drone velocities are differences of mocap poses 40 ms apart (Vicon: sub-mm noise)."""
        limit = self.method.settle_speed_mps
        if limit is None or self._slot_velocities is None:
            return True
        velocity = self._measured_velocities(t)
        if velocity is None:
            return False
        drift = (velocity - self._slot_velocities)[:, :2]
        relative = np.linalg.norm(drift, axis=1)
        if not np.all(relative[~self.cut] <= limit):
            return False
        if not self.method.settle_on_course or self._goals_xy is None:
            return True
        # Where each drone will touch down if it keeps drifting from its slot as it does now.
        carried = positions[:, :2] - self._goals_xy + drift * self._time_to_touchdown(positions)
        reach = np.linalg.norm(carried, axis=1)
        return bool(np.all(reach[~self.cut] <= self.config.mission.landing_threshold_m))

    def _measured_velocities(self, t: float) -> np.ndarray | None:
        """(N,3) m/s: each drone's displacement over mission.velocity_baseline_s ending at its
        newest frame's capture time, the start interpolated in the history. Ending at the
        newest frame, not at a fixed lag before the tick, keeps the speed unbiased whatever the
        motion capture's latency: past the newest frame the history can only hold it, which
        shortens the true baseline (a 23 ms latency read 1 m/s as 0.5). None while any drone's
        newest frame is older than mission.velocity_max_age_s, or its history is too short."""
        if self._velocities_memo is not None and self._velocities_memo[0] == t:
            return self._velocities_memo[1]  # asked again within the tick
        velocities = self._velocities_from_history(t)
        if velocities is not None:
            velocities.flags.writeable = False  # shared by this tick's callers
        self._velocities_memo = (t, velocities)
        return velocities

    def _thrust_accelerations(self, t: float, measured: np.ndarray | None) -> np.ndarray | None:
        """(N,3) m/s^2: what each drone's tilt, as motion capture last saw it, accelerates it
        at (geometry.tilt_accelerations), for the braking cap (MethodSpec.brake_for_tilt);
        zero for a drone whose motors are cut or whose motion capture is not trusted (a
        retired drone's), None without measured velocities."""
        if not self.method.brake_for_tilt or measured is None:
            return None
        accelerations = tilt_accelerations(self.mocap.quaternions)
        accelerations[self.cut | self.health.untrusted_mocap(t)] = 0.0
        return accelerations

    def _velocities_from_history(self, t: float) -> np.ndarray | None:
        mission = self.config.mission
        baseline = mission.velocity_baseline_s
        ends = self.mocap.last_seen.tolist()
        if any(t - end > mission.velocity_max_age_s for end in ends):
            return None
        rows = []
        for i, (end, now) in enumerate(zip(ends, self.mocap.positions.tolist(), strict=True)):
            start = self.mocap.position_at(i, end - baseline)
            if start is None:
                return None
            rows.append([(b - a) / baseline for b, a in zip(now, start, strict=True)])
        return np.array(rows, dtype=float).reshape(self.n, 3)

    def _confident(self, estimate: PlatformEstimate | None, factor: float = 1.0,
                   t: float | None = None, positions: np.ndarray | None = None) -> bool:
        """The estimate the swarm aims at now (predicted from the newest fix, its covariance
        grown by the prediction) within the method's confidence bound times `factor`: a track
        whose last fixes are 0.4 s old is not confident, however tight it was then. The phase
        machine asks only with a fresh estimate. With the method's `confidence_at_touchdown`
        (and `t`, `positions` given) the estimate judged is the one predicted over the part of
        the descent no fix will correct (`_time_to_touchdown`)."""
        if not self.method.descend_when_confident:
            return True
        assert estimate is not None
        if self.method.confidence_at_touchdown and t is not None and positions is not None:
            estimate = self.estimator.estimate(t + self._time_to_touchdown(positions))
        return bool(estimate.confident(factor * self.method.confidence_std_m))

    def _time_to_touchdown(self, positions: np.ndarray) -> float:
        """Seconds the swarm will fly on a prediction no fix corrects: from the commit height
        (or the highest live drone, when lower) down to the cut at mission.descent_rate_mps,
        then the free fall onto the pad. Above the commit height fresh fixes keep correcting
        the goals and a lost tag climbs the swarm back; a manoeuvre the fixes show does so at
        any height before the cut (`_manoeuvred`)."""
        mission = self.config.mission
        live = ~self.cut
        if not live.any():
            return 0.0
        above = min(float(np.max(positions[live, 2])) - self._pad_z,
                    mission.commit_height_m)
        descent = max(above - mission.touchdown_height_m, 0.0) / mission.descent_rate_mps
        return descent + float(np.sqrt(2.0 * mission.touchdown_height_m / _GRAVITY_MPS2))

    # --- goals -----------------------------------------------------------------------------

    @property
    def _pad_z(self) -> float:
        """The pad surface's height (m) for the descent and the touchdown: the robot's, as
        configured, never the camera's estimate. A ground robot's pad does not change height,
        and motion capture measures the drones' heights directly; the tag's pose gives the
        pad's height within centimetres at range, but 6-11 cm off in the last centimetres of a
        descent (software-in-the-loop flights under load, the leader low over the upright
        tag): that cut motors 18 cm up, or held drones on the pad with their motors running."""
        return self.config.pad.height_m

    def _seen_pad_z(self, estimate: PlatformEstimate | None) -> float:
        """The pad's height as the camera estimates it (the configured one without an
        estimate): what the tracking height and the floor over the pad follow."""
        if estimate is not None and estimate.valid:
            return float(estimate.position[2])
        return self.config.pad.height_m

    def _floor_z(self, estimate: PlatformEstimate | None) -> float | None:
        """Lowest setpoint (m) while the swarm flies over the robot but is not landing: half the
        tracking height above the pad, so the APF cannot press a drone into the pad. Above the
        pad as seen or as configured, whichever is higher: the floor is a bound, and the seen
        height follows the estimate, which ran 6 cm low for half a second while a follower
        crossed the robot's edge (it struck it, 5 cm under its setpoint at the lowered floor)."""
        if self.phase not in (Phase.TRACK, Phase.HOLD, Phase.SEARCH):
            return None
        mission = self.config.mission
        pad_z = max(self._seen_pad_z(estimate), self.config.pad.height_m)
        return pad_z + mission.floor_share_of_track_height * mission.track_height_above_pad_m

    def _track_z(self) -> float:
        return (self._seen_pad_z(self.last_estimate)
                + self.config.mission.track_height_above_pad_m)

    def _platform_goal(self, t: float) -> PlatformEstimate | None:
        """The platform pose and velocity the swarm aims at, as the method sees it."""
        if not self.method.predict_to_now:
            return self.estimator.estimate(t)  # hold-last: the last measured pose
        return self.estimator.estimate(t + self.method.lead_s)

    # --- the tick --------------------------------------------------------------------------

    def tick(self, obs: Observations) -> SwarmCommand:
        t = obs.t
        if self.t_start is None:
            self.t_start = t
        self._ingest(obs)
        dt = 1.0 / self.config.mission.control_rate_hz if self._last_t is None else max(
            t - self._last_t, 1e-3)
        self._last_t = t
        if not self.mocap.ready:  # nothing flies before every drone has been seen once
            return SwarmCommand.hold(t, np.full(self.n, Mode.IDLE), np.zeros((self.n, 3)),
                                     np.zeros(self.n))
        positions = self.mocap.positions.copy()
        yaws = yaw_of(self.mocap.quaternions)
        if self.home is None:
            self.home = positions.copy()
            self.home_yaws = yaws.copy()
            self.formation.assign(positions, float(yaws[self.leader]))
        self._check_health(t, obs, positions)
        positions = self.health.believed_positions(t, positions)
        estimate = self._platform_goal(t)
        if estimate is not None and estimate.valid:
            self.last_estimate = estimate
        # Phases judge the estimate's freshness; goals fall back on the last valid estimate
        # (a committed descent finishes blind on it).
        goal_estimate = estimate if estimate is not None and estimate.valid else self.last_estimate
        if self.recent_motion is not None:
            if self.phase in (Phase.TRACK, Phase.DESCEND):
                self.recent_motion.record(t, self.plausible_fixes,
                                          lambda: self.estimator.estimate(t))
            else:
                self.recent_motion.clear()
        self._goals_xy = self._compute_goals_xy(t, goal_estimate, positions)
        self._update_phase(t, positions, estimate)
        goals, goal_velocities, goal_yaws = self._goals(t, positions, yaws, goal_estimate)
        self._cut_touchdowns(t, positions)
        measured = self.health.believed_velocities(t, self._measured_velocities(t))
        plan = self.planner.step(positions, goals, dt, goal_velocities=goal_velocities,
                                 active=~self.cut & ~self.health.unreachable,
                                 floor_z=self._floor_z(goal_estimate),
                                 measured_velocities=measured,
                                 lag_opens_pairs=self.phase is not Phase.DESCEND,
                                 measured_accelerations=self._thrust_accelerations(t, measured))
        # The modes as plain ints: np.where on IntEnum members costs several times more.
        modes = np.where(self.cut, int(Mode.CUT), int(Mode.FULL_STATE)).astype(int)
        command = SwarmCommand(t, modes, plan.position, plan.velocity, plan.acceleration,
                               goal_yaws)
        self._command = command = self.health.override(command, self.home[:, 2])
        self.goals = goals
        return command

    def _check_health(self, t: float, obs: Observations, positions: np.ndarray) -> None:
        """Retire drones that cannot be flown (mission.health): out of the mission, landed
        blind in place; a lost leader aborts the mission for the others."""
        e = self.last_estimate
        platform_xy = None if e is None else e.position[:2]
        platform_v = None if e is None or e.velocity is None else e.velocity[:2]
        newly = self.health.update(t, self.mocap.last_seen, positions, obs.link_ok, ~self.cut,
                                   platform_xy, platform_v, obs.battery_critical)
        if not newly:
            return
        self.cut[newly] = True
        if self.leader in newly and self.phase not in TERMINAL and self.phase != Phase.ABORT:
            reason = self.health.retirements[self.leader].reason
            self._enter(t, Phase.ABORT, f"leader lost: {reason}")

    def _compute_goals_xy(self, t: float, estimate: PlatformEstimate | None,
                          positions: np.ndarray) -> np.ndarray | None:
        if estimate is None or not estimate.valid:
            return None
        x, y = estimate.position[:2].tolist()
        goals = self.formation.goals(np.array([x, y, 0.0]), estimate.yaw)[:, :2]
        spread = self.method.approach_spread
        if spread > 0 and self.phase != Phase.DESCEND:
            leader_goal = goals[self.leader]
            far = np.linalg.norm(positions[self.leader, :2] - leader_goal)
            far += self._still_catching_up_m(t, estimate)
            reach = (far - self.config.mission.landing_threshold_m) / \
                self.method.approach_spread_range_m
            scale = 1.0 + spread * float(np.clip(reach, 0.0, 1.0))
            goals = leader_goal + scale * (goals - leader_goal)
        return goals

    def _still_catching_up_m(self, t: float, estimate: PlatformEstimate) -> float:
        """The approach's extra reach (m): method.approach_settle_s times the fastest live
        drone's horizontal speed relative to its slot beyond the method's settle_speed_mps,
        as `_settled` judges it (the slots' velocities of the last tick, the pad's before
        there are any); unknown velocities count as catching up. Zero once the swarm is
        settled, so the layout the descent starts from is the pad's own."""
        hold = self.method.approach_settle_s
        if hold <= 0:
            return 0.0
        velocity = self._measured_velocities(t)
        if velocity is None:
            return math.inf
        slots = (self._slot_velocities if self._slot_velocities is not None
                 else np.tile(estimate.velocity, (self.n, 1)))
        relative = np.linalg.norm((velocity - slots)[:, :2], axis=1)
        fastest = float(relative[~self.cut].max(initial=0.0))
        return hold * max(fastest - (self.method.settle_speed_mps or 0.0), 0.0)

    def _goals(self, t: float, positions: np.ndarray, yaws: np.ndarray,
               estimate: PlatformEstimate | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Goals (N,3), goal velocities (N,3) and yaws (N,) for the current phase."""
        assert self.home is not None and self.home_yaws is not None  # set by tick() first
        mission = self.config.mission
        n = self.n
        zero_v = np.zeros((n, 3))
        phase = self.phase
        if phase == Phase.TAKEOFF:
            goals = self.home.copy()
            goals[:, 2] = self.home[:, 2] + mission.takeoff_height_m
            return goals, zero_v, self.home_yaws.copy()
        if phase == Phase.SEARCH:
            search_velocity = zero_v
            spread = 1.0  # the formation's offsets from the leader, times the pad's layout
            leader_goal = positions[self.leader].copy()
            leader_goal[2] = max(self.home[self.leader, 2] + mission.takeoff_height_m,
                                 leader_goal[2])
            if self.last_estimate is not None:
                # Stand off behind where the pad was last seen (or is predicted to be now),
                # above the tracking height: the forward camera sees the upright tag from there,
                # not from over the pad.
                e = self._coasted(t) or self.last_estimate
                heading = e.yaw
                behind = np.array([np.cos(heading), np.sin(heading)]) * mission.search_standoff_m
                leader_goal[:2] = e.position[:2] - behind
                leader_goal[2] = e.position[2] + mission.search_height_above_pad_m
                look = self._search_look(t, positions[self.leader], e)
                if self.method.approach_settle_s > 0:  # away from the pad: opened
                    spread = self._search_spread()
                if self.method.coast_when_lost_s > 0:
                    # The stand-off point moves with the prediction: fly with it, or a fast
                    # robot leaves the swarm v / (2 xi) behind (2 m at 4.2 m/s).
                    search_velocity = np.tile(e.velocity, (n, 1))
                    search_velocity[:, 2] = 0.0
            elif self.method.search_pattern == "spiral":
                point = self._spiral_search(t).at(t - self._spiral_since)
                leader_goal = np.append(point.position_xy,
                                        self.home[self.leader, 2] + mission.search_spiral_height_m)
                heading, look = point.heading, point.look
                search_velocity = np.zeros((n, 3))
                search_velocity[:, :2] = point.velocity_xy
                # Opened as on the approach: the spiral turns the formation about the take-off
                # centre, and the pad's 28 cm spacing left a follower inside the leader's reach.
                spread = self._search_spread()
            else:
                # The followers keep the take-off heading's formation round the leader; the
                # leader's yaw setpoint turns at the configured rate from where it began (a
                # setpoint one step past the measured yaw turned it at a tenth of that).
                if self._spin_from is None:
                    self._spin_from = (t, float(yaws[self.leader]))
                since, from_yaw = self._spin_from
                heading = float(self.home_yaws[self.leader])
                look = float(wrap_angle(from_yaw + mission.search_yaw_rate_rad_s * (t - since)))
            goals = self.formation.around_leader(leader_goal, heading)
            if spread != 1.0:
                goals = leader_goal + spread * (goals - leader_goal)
            search_yaws = np.full(n, heading)
            search_yaws[self.leader] = look
            return goals, search_velocity, search_yaws
        if phase == Phase.HOLD:
            coasted = self._coasted(t)
            assert self.hold_point is not None  # set by _lose_tag, the only way into HOLD
            if coasted is None:
                return self.hold_point.copy(), zero_v, yaws.copy()
            # Follow where the platform is predicted to be, at the hold's climbed height.
            centre = np.append(coasted.position[:2], 0.0)
            goals = self.formation.goals(centre, coasted.yaw)
            if self.method.approach_settle_s > 0:  # away from the pad: opened
                leader_goal = goals[self.leader]
                goals = leader_goal + self._search_spread() * (goals - leader_goal)
            goals[:, 2] = self.hold_point[:, 2]
            velocity = np.tile(coasted.velocity, (n, 1))
            velocity[:, 2] = 0.0
            return goals, velocity, np.full(n, coasted.yaw)
        if phase == Phase.ABORT:
            return self._abort_goals(positions, estimate), zero_v, yaws.copy()
        if phase in (Phase.LANDED, Phase.DONE):
            return positions.copy(), zero_v, yaws.copy()
        # TRACK and DESCEND: the slots on the moving pad. Entered only with a fresh estimate,
        # so there is a last valid one and its slots.
        assert estimate is not None
        goals, slot_velocity = self._track_slots(estimate)
        velocity = zero_v if slot_velocity is None else slot_velocity
        if phase == Phase.TRACK and self.tag_view is not None:
            velocity = self._keep_tag_in_view(t, positions, estimate, goals, velocity)
        if phase == Phase.DESCEND:
            elapsed = t - self.phase_since
            pad_z = self._pad_z
            bottom = pad_z - mission.descent_below_pad_m
            assert self.descent_start_z is not None  # set on entering DESCEND
            z = np.maximum(self.descent_start_z - mission.descent_rate_mps * elapsed, bottom)
            goals[:, 2] = z
            velocity = velocity.copy()
            velocity[:, 2] = np.where(z > bottom, -mission.descent_rate_mps, 0.0)
        self._slot_velocities = velocity
        yaws = np.full(n, estimate.yaw)
        if self.method.look_at_tag:
            yaws[self.leader] = self._leader_look_yaw(positions[self.leader], goals[self.leader],
                                                      estimate)
        return goals, velocity, yaws

    def _track_slots(self, estimate: PlatformEstimate) -> tuple[np.ndarray, np.ndarray | None]:
        """The slots (`_goals_xy`) at the tracking height (N,3) and, when the method gives the
        goals a velocity, the slots' velocities (N,3), else None. Built on floats: the same
        operations as on the rows, without numpy's cost per call for a few drones."""
        assert self._goals_xy is not None
        rows = self._goals_xy.tolist()
        z = self._track_z()
        goals = np.array([[x, y, z] for x, y in rows], dtype=float).reshape(self.n, 3)
        if self.method.goal_velocity == "none" or estimate.velocity is None:
            return goals, None
        vx, vy = estimate.velocity[:2].tolist()
        cx, cy = estimate.position[:2].tolist()
        w = estimate.yaw_rate
        # A rotating pad moves off-centre slots sideways: v_slot = v + omega x r.
        velocity = [[vx - w * (y - cy), vy + w * (x - cx), 0.0] for x, y in rows]
        return goals, np.array(velocity, dtype=float).reshape(self.n, 3)

    def _keep_tag_in_view(self, t: float, positions: np.ndarray, estimate: PlatformEstimate,
                          goals: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Move `goals` (in place) back along the platform's heading until the leader's camera,
        at its goal, sees the tag's lower edge inside its frame at the leader's measured height
        (mission.tag_view); returns the goals' velocities, their along-heading part no
        faster than the tag's least position moves. The tag is placed where the robot can be
        at the least: the estimate, or the last fix carried on under the declared brake, when
        that is farther back (a filter that has not yet seen a brake, or no fix at all, predicts
        the robot past where it may have stopped). The slots themselves (`_goals_xy`, the
        descent's threshold) are unchanged: a swarm held back does not descend."""
        assert self.tag_view is not None
        self.tag_view_shift_m = 0.0
        heading = np.array([np.cos(estimate.yaw), np.sin(estimate.yaw)])
        speed = float(estimate.velocity[:2] @ heading)
        pad_along, pad_speed = float(estimate.position[:2] @ heading), speed
        fix = self.last_fix
        if fix is not None:
            age = max(t - fix.t_capture, 0.0)
            brake = self.config.platform.max_brake_mps2
            braked = float(fix.position[:2] @ heading) + braking_reach_m(speed, age, brake)
            if braked < pad_along:
                pad_along, pad_speed = braked, max(speed - brake * age, 0.0)
        leader = self.leader
        above_pad = float(positions[leader, 2] - estimate.position[2])
        leader_along = float(goals[leader, :2] @ heading)
        slot_to_tag = (float(estimate.position[:2] @ heading) + self.tag_view.tag_ahead_m
                       - leader_along - self.tag_view.camera_ahead_m)
        shift = self.tag_view.goal_shift_m(leader_along, pad_along + self.tag_view.tag_ahead_m,
                                           above_pad, slot_to_tag)
        if shift <= 0.0:
            return velocity
        self.tag_view_shift_m = shift
        goals[:, :2] -= shift * heading
        velocity = velocity.copy()
        along = velocity[:, :2] @ heading
        excess = np.maximum(along - pad_speed, 0.0)
        velocity[:, :2] -= excess[:, None] * heading
        return velocity

    def _leader_look_yaw(self, leader_position: np.ndarray, leader_goal: np.ndarray,
                         estimate: PlatformEstimate) -> float:
        """The leader's yaw: toward the tag while it is far from its slot, the platform's heading
        once near it (rad). On a curve the platform's heading does not point from a drone metres
        behind to the pad, and the forward camera would lose the tag; near the slot the bearing
        to the tag is the heading anyway, and the heading does not jitter with the drone's
        position error. Blend from mission.look_at_tag_near_m (heading) to look_at_tag_far_m
        (bearing) from the slot."""
        c, s = np.cos(estimate.yaw), np.sin(estimate.yaw)
        tx, ty, _ = self.config.tag.position_m
        tag_xy = estimate.position[:2] + np.array([c * tx - s * ty, s * tx + c * ty])
        to_tag = tag_xy - leader_position[:2]
        bearing = float(np.arctan2(to_tag[1], to_tag[0]))
        distance = float(np.linalg.norm(leader_goal[:2] - leader_position[:2]))
        near, far = self.config.mission.look_at_tag_near_m, self.config.mission.look_at_tag_far_m
        weight = float(np.clip((distance - near) / (far - near), 0.0, 1.0))
        return float(estimate.yaw + weight * wrap_angle(bearing - estimate.yaw))

    def _search_look(self, t: float, leader_position: np.ndarray, e: PlatformEstimate) -> float:
        """The leader's yaw while searching with a last estimate. The paper's method looks
        along the platform's last heading. A coasting method looks at where the pad should
        be, and once that has not shown the tag for mission.search_scan_after_s, turns on the
        spot at mission.search_yaw_rate_rad_s: a prediction gone wrong (a robot that turned) is
        then still found within one turn, instead of when the robot happens to cross the
        camera's view."""
        if self.method.coast_when_lost_s <= 0:
            return e.yaw
        to_pad = e.position[:2] - leader_position[:2]
        mission = self.config.mission
        near = mission.look_at_tag_near_m  # closer, the bearing to the pad is noise
        look = float(np.arctan2(to_pad[1], to_pad[0])) if np.hypot(*to_pad) > near else e.yaw
        waited = t - self.phase_since - mission.search_scan_after_s
        return float(wrap_angle(look + mission.search_yaw_rate_rad_s * max(waited, 0.0)))

    def _search_spread(self) -> float:
        """The spiral's formation: the pad's layout opened 1 + approach_spread times."""
        return 1.0 + self.method.approach_spread

    def _spiral_search(self, t: float) -> SpiralSearch:
        """The spiral around where the swarm took off (motion capture at the first tick), from
        the leader's take-off point and heading; built, and its clock started, on first use."""
        if self.spiral is None:
            assert self.home is not None and self.home_yaws is not None  # set by tick() first
            # The formation's offsets from the leader in its heading's frame (formation_goals).
            offsets = self._search_spread() * (self.formation.slots
                                               - self.formation.slots[self.leader])
            self.spiral = SpiralSearch(self.config.mission, self.home[:, :2].mean(axis=0),
                                       self.home[self.leader, :2],
                                       float(self.home_yaws[self.leader]), offsets)
            self._spiral_since = t
        return self.spiral

    def _coasted(self, t: float) -> PlatformEstimate | None:
        """The estimator's prediction of the platform while the tag is lost, carried at most
        the method's coast_when_lost_s past the last fix and then held there (its velocity
        zeroed); None when the method does not coast or nothing was ever seen."""
        horizon = self.method.coast_when_lost_s
        if horizon <= 0 or self.last_estimate is None:
            return None
        now = self.estimator.estimate(t)
        if not np.isfinite(now.age_s):
            return None
        last_fix = t - now.age_s
        if t <= last_fix + horizon:
            return now
        held = self.estimator.estimate(last_fix + horizon)
        return PlatformEstimate(t, held.position, np.zeros(3), held.yaw, 0.0,
                                held.position_cov, held.valid, now.age_s)

    def _abort_goals(self, positions: np.ndarray,
                     estimate: PlatformEstimate | None) -> np.ndarray:
        """Fly clear of the robot, then descend to the floor."""
        assert self.home is not None  # set by tick() first
        if self.safe_spot is None:
            self.safe_spot = positions + self._safe_landing_offset(positions.mean(axis=0))
        goals = self.safe_spot.copy()
        mission = self.config.mission
        arrived = np.linalg.norm(positions[:, :2] - goals[:, :2], axis=1) < mission.abort_arrival_m
        descend_from = self.safe_spot[:, 2]
        floor_z = self.home[:, 2]
        goals[:, 2] = np.where(arrived, floor_z - mission.descent_below_pad_m, descend_from)
        return goals

    def _safe_landing_offset(self, centroid: np.ndarray) -> np.ndarray:
        """Where an abort lands the swarm, from where it is: mission.safe_landing_offset_m
        turned to the platform's last heading, or that offset reversed or turned by 90 degrees,
        whichever keeps the landing spot farthest from where the robot may drive in the next
        mission.abort_clear_horizon_s: the last estimate carried on its coordinated turn, and
        anywhere along its heading line, forward or back, at the declared platform top speed.
        Judged from the robot's last position alone, a swarm tracking a little ahead of a moving
        pad turned its landing spot forward, onto the robot's path, and was run over; judged
        from the estimate alone, a standing robot's velocity noise (7 mm/s backward) chose the
        spot 2 m ahead of it, and it drove on into the landing swarm. A differential drive
        cannot move sideways: beside its line is where it cannot come in a hurry."""
        offset = np.array(self.config.mission.safe_landing_offset_m, dtype=float)
        e = self.last_estimate
        if e is None:
            return offset
        away = rot_z(e.yaw) @ offset
        candidates = [away, rot_z(np.pi) @ away, rot_z(np.pi / 2) @ away,
                      rot_z(-np.pi / 2) @ away]
        horizon_s = self.config.mission.abort_clear_horizon_s
        x, y = e.position[:2].tolist()
        vx, vy = e.velocity[:2].tolist()
        predicted = [coordinated_turn_xy(x, y, vx, vy, e.yaw_rate, dt)
                     for dt in np.linspace(0.0, horizon_s, 26).tolist()]
        reach = self.config.platform.max_speed_mps * horizon_s
        line = e.position[:2] + np.outer(np.linspace(-reach, reach, 51),
                                         [np.cos(e.yaw), np.sin(e.yaw)])
        track = np.vstack([np.array(predicted), line])

        def clearance(candidate: np.ndarray) -> float:
            spot = centroid[:2] + candidate[:2]
            return float(np.min(np.linalg.norm(track - spot, axis=1)))

        return max(candidates, key=clearance)  # the first of equals: the configured direction

    def _cut_touchdowns(self, t: float, positions: np.ndarray) -> None:
        assert self.home is not None  # set by tick() first
        mission = self.config.mission
        if self.phase == Phase.DESCEND:
            height = positions[:, 2] - self._pad_z
            newly = (~self.cut) & (height < mission.touchdown_height_m)
        elif self.phase == Phase.ABORT:
            newly = (~self.cut) & (positions[:, 2] - self.home[:, 2] < mission.touchdown_height_m)
            newly &= self.safe_spot is not None
        else:
            return
        for i in np.flatnonzero(newly):
            self.log.cut_times[int(i)] = t
        self.cut |= newly

    @property
    def finished(self) -> bool:
        if self.phase not in TERMINAL:
            return False
        if self.home is None:
            return True
        assert self._last_t is not None  # tick() sets it before home
        if (self.log.cut_times and self._last_t - max(self.log.cut_times.values())
                < self.config.mission.cut_repeat_s):
            return False  # every tick re-sends the cut: a lost packet is not a drone left on
        return self.health.all_down(self._last_t, self.home[:, 2], self.mocap.positions)
