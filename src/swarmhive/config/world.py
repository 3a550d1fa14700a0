"""The world a trial is flown in (issue 14): the robot's path, wind, sensor and link models,
the start, the simulator's settings and the injected faults. Only the simulator reads it."""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from swarmhive.config.base import (
    FiniteFloat,
    NonNegativeFloat,
    PositiveFloat,
    Probability,
    StrictModel,
    Vector3,
    check_range,
)
from swarmhive.config.vehicles import ControllerGains
from swarmhive.geometry import fillet_tangent_lengths, polyline_corners

# Bounds of the world's rates and of the detector (issue 15): outside them a trial crashes
# the process or flies nonsense. MIN_SIM_RATE_HZ is the onboard position loop's rate
# (sim.controller.POSITION_LOOP_HZ) and MissionSpec's top control rate.
MIN_SIM_RATE_HZ = 100.0
MAX_SIM_RATE_HZ = 10_000.0
MIN_MOCAP_RATE_HZ = 10.0
MAX_QUAD_DECIMATE = 4.0
MAX_DETECTOR_THREADS = 64


class RobotPath(StrictModel):
    """The robot's path (sim.robot), in the robot's start frame: it starts at the origin
    heading +x, turned to the world by `RobotSpec.heading_rad`."""

    kind: Literal["stationary", "line", "arc", "circle", "s_curve", "stop_and_go",
                  "waypoints"] = "line"
    speed_mps: NonNegativeFloat = 0.0
    accel_mps2: PositiveFloat = 0.5  # acceleration limit of the differential drive
    radius_m: PositiveFloat = 2.0  # arc and circle; the fillets of a waypoints route
    s_curve_amplitude_m: PositiveFloat = 1.0
    s_curve_wavelength_m: PositiveFloat = 6.0
    stop_period_s: PositiveFloat = 4.0  # stop-and-go: drive, then stop, each this long
    start_delay_s: NonNegativeFloat = 0.0
    arc_angle_rad: PositiveFloat = 1.5708  # arc: turn left this much on radius_m, then straight
    # waypoints: the route from the origin through these points (m), the corners rounded with
    # fillets of radius_m, then straight on; the first leg runs along +x.
    waypoints_m: list[tuple[FiniteFloat, FiniteFloat]] = Field(default_factory=list)

    @model_validator(mode="after")
    def _route(self) -> RobotPath:
        if self.kind == "waypoints":
            check_waypoint_route(self.waypoints_m, self.radius_m)
        return self


MAX_WAYPOINT_TURN_RAD = math.radians(170.0)  # sharper, the fillet's tangents run off to infinity


def check_waypoint_route(waypoints: list[tuple[float, float]], radius_m: float) -> None:
    """One-line errors of a waypoints route: at least one point, the first leg along +x (the
    robot starts heading +x), no turn sharper than 170 degrees, and every leg long enough for
    the fillets at both its ends."""
    name = "robot.path.waypoints_m"
    if not waypoints:
        raise ValueError(f"{name}: a waypoints path needs at least one point")
    points = np.vstack([[0.0, 0.0], np.asarray(waypoints, dtype=float)])
    lengths, headings, turns = polyline_corners(points)
    if lengths[0] <= 0.0 or abs(points[1, 1]) > 1e-9 or points[1, 0] <= 0.0:
        raise ValueError(f"{name}: the first point must lie ahead on +x (the robot starts "
                         f"heading +x), got {list(waypoints[0])}")
    if np.any(np.abs(turns) > MAX_WAYPOINT_TURN_RAD):
        k = int(np.argmax(np.abs(turns) > MAX_WAYPOINT_TURN_RAD))
        raise ValueError(f"{name}: the turn at point {k} is "
                         f"{math.degrees(abs(turns[k])):.0f} degrees, more than 170")
    tangents = np.concatenate([[0.0], fillet_tangent_lengths(turns, radius_m), [0.0]])
    short = lengths < tangents[:-1] + tangents[1:] - 1e-9
    if np.any(short):
        k = int(np.argmax(short))
        raise ValueError(f"{name}: leg {k} is {lengths[k]:.2f} m, too short for its fillets "
                         f"of robot.path.radius_m {radius_m:g} m (needs "
                         f"{tangents[k] + tangents[k + 1]:.2f} m)")


class RobotSpec(StrictModel):
    body_radius_m: PositiveFloat = 0.50  # the cylinder under the pad (paper, section III-C)
    wheel_base_m: PositiveFloat = 0.40
    # The robot's heading at t=0 (rad, world frame, counter-clockwise from +x): its whole path
    # is turned by it about the origin.
    heading_rad: FiniteFloat = 0.0
    path: RobotPath = RobotPath()

    @model_validator(mode="after")
    def _heading(self) -> RobotSpec:
        check_range("heading_rad", self.heading_rad, -math.pi, math.pi, "rad")
        return self


class LatencyModel(StrictModel):
    """How late each of the leader's detections reaches the ground station.

    Mid-exposure to the frame in the Pi's memory (readout), then the Pi 4's compute, which
    depends on the tracker's mode (a full-frame search, or the region around the tracked tag),
    then the link. The Pi is busy only while computing: a frame that arrives while it is busy
    is skipped. Defaults are estimates (the paper reports none); their derivation is in
    swarmhive/vision/latency.py. Measure on the Pi and override."""

    readout_s: NonNegativeFloat = 0.012  # Pi Camera v2 640x480 binned mode: ~11 ms readout
    full_frame_compute_mean_s: NonNegativeFloat = 0.025  # AprilTag 3 at decimate 2, Pi 4 core
    roi_compute_mean_s: NonNegativeFloat = 0.009  # ROI detection + pose + LK flow, Pi 4 core
    compute_std_fraction: NonNegativeFloat = 0.2  # spread of compute time, relative
    link_mean_s: NonNegativeFloat = 0.005  # one local Wi-Fi hop
    link_std_s: NonNegativeFloat = 0.002


class VisionSpec(StrictModel):
    quad_decimate: PositiveFloat = 2.0
    # AprilTag's threads. Above 1 its clustering has a data race upstream (AprilRobotics/
    # apriltag issue 387): a detect on 2 threads crashed a test process once (a segfault).
    threads: int = Field(1, ge=1)
    roi_margin_px: int = Field(40, ge=0)
    max_predicted_frames: int = Field(5, ge=0)  # flow keeps the track this many frames
    max_range_m: PositiveFloat = 6.0  # pose gate: detections beyond are rejected
    latency: LatencyModel = LatencyModel()

    @model_validator(mode="after")
    def _detector_can_run(self) -> VisionSpec:
        # AprilTag crashes the process (a segmentation fault) on an image decimated below a
        # few pixels; the tracker's smallest region is 16 px (vision.detector), 4 px at 4.
        check_range("quad_decimate", self.quad_decimate, 1, MAX_QUAD_DECIMATE)
        check_range("threads", self.threads, high=MAX_DETECTOR_THREADS, why="a Pi 4 has 4 cores")
        return self


# --- sensors and links (swarmhive.sim.mocap, swarmhive.sim.link) --------------------------------


class MocapSpec(StrictModel):
    rate_hz: PositiveFloat = 100.0
    position_noise_m: NonNegativeFloat = 0.0005  # Vicon Vantage: sub-millimetre
    attitude_noise_rad: NonNegativeFloat = 0.002
    latency_s: NonNegativeFloat = 0.005
    dropout_prob: Probability = 0.0

    @model_validator(mode="after")
    def _rate(self) -> MocapSpec:
        # Slower than this, the ground station's 0.3 s staleness gate (HealthSpec) retires
        # every drone between two frames (0.01 Hz: the trial aborts).
        check_range("rate_hz", self.rate_hz, low=MIN_MOCAP_RATE_HZ, unit="Hz")
        return self


class LinkSpec(StrictModel):
    command_rate_hz: PositiveFloat = 50.0  # ground station -> Crazyflies
    command_latency_s: NonNegativeFloat = 0.005
    command_drop_prob: Probability = 0.0


# --- wind (swarmhive.sim.wind) -----------------------------------------------------------------


class WindSpec(StrictModel):
    mean_mps: Vector3 = (0.0, 0.0, 0.0)
    gust_intensity_mps: NonNegativeFloat = 0.0  # Dryden sigma
    gust_length_scale_m: PositiveFloat = 10.0



class SwarmStart(StrictModel):
    """Where the swarm sits at t=0, on the floor, in a line across the direction to the robot.

    `bearing_rad` is where the line's centre lies seen from the robot, from its heading (+x at
    t=0), counter-clockwise: pi is behind it (the paper), +-pi/2 beside it, 0 ahead of it.
    The distance from the robot is drawn per trial from `distance_behind_m`."""

    distance_behind_m: tuple[float, float] = (2.0, 4.0)  # drawn per trial (paper: up to 4 m)
    lateral_jitter_m: NonNegativeFloat = 0.3
    spacing_m: PositiveFloat = 0.5
    bearing_rad: FiniteFloat = math.pi

    @model_validator(mode="after")
    def _bearing(self) -> SwarmStart:
        check_range("bearing_rad", self.bearing_rad, -math.pi, math.pi, "rad")
        return self


class SimSpec(StrictModel):
    rate_hz: PositiveFloat = 500.0  # dynamics and attitude/rate control (Crazyflie: 500 Hz)
    ground_effect: bool = True  # Cheeseman-Bennett, near the floor and the pad
    ground_effect_max: Annotated[float, Field(ge=1)] = 1.6  # clip of T_IGE / T_OGE
    integrator: Literal["rk4"] = "rk4"
    # Touching a surface faster than this (relative to it) breaks the drone: a Crazyflie
    # survives drops of ~20 cm (2 m/s), landing legs absorb no more.
    crash_speed_mps: PositiveFloat = 2.0
    # Touchdown after the motor cut (sim.world): the feet strike the pad, the frame bounces and
    # slides. Horizontal scatter, 1 sigma per axis, per m/s of impact speed: a drop from the
    # 7 cm cut height strikes at 1.2 m/s and scatters 2.8 cm, which with the swarm's hover
    # error gives the paper's static landing RMSE (4.4 cm, Table I). See docs/calibration.md.
    touchdown_scatter_m_per_mps: NonNegativeFloat = 0.024
    pad_friction: PositiveFloat = 0.5  # feet on the pad: a sliding drone stops in v^2 / 2 mu g

    @model_validator(mode="after")
    def _rate(self) -> SimSpec:
        # The onboard position loop runs at 100 Hz (sim.controller): a slower simulator runs
        # it slower and crashes the drones (20 Hz), and the ground station's control rate,
        # at most 100 Hz (MissionSpec), would outrun the world's clock. A faster one than
        # this runs for hours a trial of a minute.
        check_range("rate_hz", self.rate_hz, MIN_SIM_RATE_HZ, MAX_SIM_RATE_HZ, "Hz")
        return self


class FaultSpec(StrictModel):
    """Injected faults (issue 9; sim.faults, sim.backend, sim.world). All off by default.

    Times are simulated seconds from the trial's start; a window is [start, start + duration).
    Drone indices are positions in `drones`; None picks the default victim (the first follower,
    i.e. the drone after the leader). Probabilities are per camera frame or per mocap frame.
    """

    # Vision: the tag region covered by an occluder (a hand, a prop) for a window, or in random
    # bursts of `tag_occlusion_burst_frames` frames starting with this per-frame probability.
    tag_occlusion_start_s: float | None = None
    tag_occlusion_duration_s: NonNegativeFloat = 0.0
    tag_occlusion_burst_prob: Probability = 0.0
    tag_occlusion_burst_frames: int = Field(15, ge=1)  # 0.5 s at 30 fps
    whole_frame_occlusion: bool = False  # cover the whole frame, not only the tag region
    # False detections, added to the real one: another tag id, a mirrored pose (the planar
    # ambiguity of a small tag: the tag seen flipped about its vertical axis) or the right id
    # displaced by a random offset of `false_detection_offset_m` (1 sigma per axis).
    false_detection_prob: Probability = 0.0
    false_detection_kind: Literal["other_id", "mirrored", "displaced"] = "other_id"
    false_detection_offset_m: NonNegativeFloat = 0.5
    frame_drop_prob: Probability = 0.0
    # A burst of motion blur over the whole frame (a shake), `blur_px` long, horizontal.
    blur_start_s: float | None = None
    blur_duration_s: NonNegativeFloat = 0.0
    blur_px: NonNegativeFloat = 12.0
    latency_spike_prob: Probability = 0.0
    latency_spike_s: NonNegativeFloat = 0.0
    # Motion capture: random per-drone dropouts, a dropout window of one drone, a frozen pose
    # (the last frame re-sent with valid=True), and two rigid bodies swapped from a time on.
    mocap_dropout_prob: Probability = 0.0
    mocap_dropout_drone: int | None = Field(None, ge=0)  # with start: the dropout window's drone
    mocap_dropout_start_s: float | None = None
    mocap_dropout_duration_s: NonNegativeFloat = 0.0
    mocap_freeze_drone: int | None = Field(None, ge=0)
    mocap_freeze_start_s: float | None = None
    mocap_freeze_duration_s: NonNegativeFloat = 0.0
    mocap_swap_at_s: float | None = None  # swap the rows of the two drones below from then on
    mocap_swap_drones: tuple[int, int] | None = None  # None: the leader and the first follower
    # Links: the leader-to-ground stream cut for a window, delayed by a constant extra latency
    # for a window, or reordered (each detection held back up to `reorder_max_s` at random).
    leader_link_cut_start_s: float | None = None
    leader_link_cut_duration_s: NonNegativeFloat = 0.0
    leader_link_delay_start_s: float | None = None
    leader_link_delay_duration_s: NonNegativeFloat = 0.0
    leader_link_delay_s: NonNegativeFloat = 0.0
    leader_link_reorder_prob: Probability = 0.0
    leader_link_reorder_max_s: NonNegativeFloat = 0.1
    follower_link_loss_start_s: float | None = None
    follower_link_loss_duration_s: NonNegativeFloat = 0.0
    follower_link_loss_drone: int | None = Field(None, ge=0)
    # Vehicles: a gust while the swarm is within `gust_height_m` of the pad (touchdown), one
    # drone's thrust scaled by `weak_motor_factor` (a worn motor), the robot braking at its
    # acceleration limit or turning at a constant yaw rate from a time on.
    gust_at_touchdown_mps: Vector3 = (0.0, 0.0, 0.0)
    gust_height_m: PositiveFloat = 0.25  # above the pad, any drone
    gust_duration_s: PositiveFloat = 1.0
    weak_motor_factor: Annotated[float, Field(gt=0, le=1)] = 1.0
    weak_motor_drone: int | None = Field(None, ge=0)
    robot_brake_at_s: float | None = None
    robot_turn_at_s: float | None = None
    robot_turn_rate_rad_s: float = 0.5




class CameraSensorSpec(StrictModel):
    """How the leader's camera sensor degrades a frame (the renderer's model; the ground
    station knows the camera's geometry and exposure, never its noise)."""

    noise_std: NonNegativeFloat = 2.0  # sensor noise, grey levels (0-255)
    defocus_sigma_px: NonNegativeFloat = 0.0  # Gaussian blur of an out-of-focus lens, px


class FirmwareSpec(StrictModel):
    """What the simulated drones' onboard software does when setpoints stop arriving: one model
    for the simulator (sim.backend) and the CRTP emulator (sim.crtp), in sim.onboard.

    `link_loss: stock` is a stock Crazyflie (firmware commander.c): the last streamed setpoint
    is kept for `watchdog_level_s`, then the drone levels out (attitude level, height held,
    coasting on its speed), and after `watchdog_shutdown_s` its motors stop: it falls.
    `link_loss: hold_and_land` is a named non-stock option, what the ground station's blind
    landing assumes (config.HealthSpec): after `hold_after_s` the last position setpoint is held
    at rest (not during a landing, a setpoint descending faster than `landing_vz_mps`), after
    `land_after_s` the drone descends straight down from it at `land_descent_mps` and stops its
    motors once it rests. A real Crazyflie needs custom firmware for it."""

    link_loss: Literal["stock", "hold_and_land"] = "stock"
    watchdog_level_s: PositiveFloat = 0.5  # COMMANDER_WDT_TIMEOUT_STABILIZE
    watchdog_shutdown_s: PositiveFloat = 2.0  # COMMANDER_WDT_TIMEOUT_SHUTDOWN
    hold_after_s: PositiveFloat = 0.1  # 5 missed setpoints at the 50 Hz control rate
    land_after_s: PositiveFloat = 1.0
    land_descent_mps: PositiveFloat = 0.3
    landing_vz_mps: NonNegativeFloat = 0.05
    # CONFIG_MOTORS_REQUIRE_ARMING: a stock Crazyflie 2.1 arms itself once its pre-flight
    # checks pass; a Crazyflie 2.1 Brushless (or a build with it set) flies only after an
    # arming request, and disarms itself 3 s after landing (the supervisor's landing timeout).
    motors_require_arming: bool = False

    @model_validator(mode="after")
    def _ordered(self) -> FirmwareSpec:
        if self.watchdog_shutdown_s <= self.watchdog_level_s:
            raise ValueError("firmware.watchdog_shutdown_s: must be later than watchdog_level_s")
        if self.land_after_s <= self.hold_after_s:
            raise ValueError("firmware.land_after_s: must be later than hold_after_s")
        return self


class WorldSections(StrictModel):
    """The sections of a scenario that describe the simulated world (shared by `WorldSpec`
    and `Scenario`)."""

    robot: RobotSpec = RobotSpec()
    start: SwarmStart = SwarmStart()
    mocap: MocapSpec = MocapSpec()
    link: LinkSpec = LinkSpec()
    wind: WindSpec = WindSpec()
    sim: SimSpec = SimSpec()
    faults: FaultSpec = FaultSpec()
    vision: VisionSpec = VisionSpec()
    camera_sensor: CameraSensorSpec = CameraSensorSpec()
    firmware: FirmwareSpec = FirmwareSpec()
    controllers: dict[str, ControllerGains] = {}


class WorldSpec(WorldSections):
    """The simulated world of a scenario: what a ground station never reads."""
