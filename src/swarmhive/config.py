"""Scenario and parameter models, YAML loading, and errors that name the field.

A scenario is everything one trial needs: the vehicles, the swarm, the robot and its pad, the
leader's camera and vision pipeline, the sensor and link models, the planner, the mission's
thresholds and the simulator's settings. The paper's setup is the embedded default
(`scenarios/paper.yaml`); users edit a copy (`swarmhive scenario show > my.yaml`).

Units are SI, angles in radians unless the field name says `_deg`. Every model forbids unknown
keys, so a typo in a scenario file is an error, not a silently ignored line.

Each subsystem owns one section below; add fields there, with units and a source in a comment.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Vector3 = tuple[float, float, float]


class ScenarioError(ValueError):
    """A scenario (file, CLI override) is invalid. `str(err)` is one line naming the field."""


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- vehicles (swarmhive.sim.dynamics, swarmhive.sim.controller) -------------------------------


class VehicleType(StrictModel):
    """A quadrotor airframe in X configuration. Rotor i sits at angle 45 + 90 i degrees."""

    mass_kg: PositiveFloat
    arm_length_m: PositiveFloat  # centre to rotor axis
    body_radius_m: PositiveFloat  # collision radius: the sphere that holds frame and props
    inertia_kgm2: Vector3  # principal moments Ixx, Iyy, Izz about the body axes
    thrust_coeff: PositiveFloat  # N / (rad/s)^2: thrust of one rotor = k_f * omega^2
    torque_coeff: PositiveFloat  # N m / (rad/s)^2: yaw reaction torque = k_m * omega^2
    rotor_speed_max_rad_s: PositiveFloat
    rotor_speed_min_rad_s: NonNegativeFloat = 0.0
    motor_time_constant_s: PositiveFloat  # first-order lag of the rotor speed
    rotor_radius_m: PositiveFloat  # for the ground-effect model
    drag_coeff: Vector3 = (0.0, 0.0, 0.0)  # N / (m/s), linear drag along body x, y, z
    camera_mount_m: Vector3 = (0.0, 0.0, 0.0)  # camera position in the body frame (leader only)

    @model_validator(mode="after")
    def _hover_possible(self) -> VehicleType:
        max_thrust = 4 * self.thrust_coeff * self.rotor_speed_max_rad_s**2
        if max_thrust <= self.mass_kg * 9.81:
            raise ValueError(
                f"max thrust {max_thrust:.3f} N cannot lift {self.mass_kg} kg "
                "(raise thrust_coeff or rotor_speed_max_rad_s)"
            )
        return self


class ControllerGains(StrictModel):
    """The onboard cascaded controller (position -> velocity -> attitude -> rate), per vehicle.

    Defaults are the Crazyflie firmware's PID defaults converted to SI (position_controller_pid.c:
    pos kp 2; vel kp 25 deg/(m/s) -> g tan(25 deg) = 4.6 m/s^2 per m/s, ki 1 deg/(m s) -> 0.17;
    z vel kp 25 / ki 15 thrust units -> ~7 / ~4 m/s^2; xyVelMax = zVelMax = 1 m/s; rpLimit
    20 deg), with attitude and rate gains tuned for the simulated 30 ms motor lag (sim.controller).
    """

    kp_pos: Vector3 = (2.0, 2.0, 2.0)  # 1/s, position error -> velocity command
    ki_pos: Vector3 = (0.0, 0.0, 0.0)  # 1/s^2 (firmware z 0.5 winds up while vel-limited)
    kp_vel: Vector3 = (4.6, 4.6, 7.0)  # 1/s, velocity error -> acceleration
    ki_vel: Vector3 = (0.17, 0.17, 2.0)  # 1/s^2
    kp_att: Vector3 = (8.0, 8.0, 4.0)  # 1/s, attitude error -> body-rate command
    kp_rate: Vector3 = (25.0, 25.0, 15.0)  # 1/s, rate error -> angular acceleration
    max_tilt_rad: PositiveFloat = 0.35  # firmware rpLimit 20 deg
    max_velocity_mps: PositiveFloat = 1.0  # firmware xyVelMax
    max_climb_rate_mps: PositiveFloat = 1.0  # firmware zVelMax
    max_yaw_rate_rad_s: PositiveFloat = 3.5  # ~200 deg/s
    pos_integral_limit_m: PositiveFloat = 2.0  # anti-windup, m s
    vel_integral_limit_mps: PositiveFloat = 1.0  # anti-windup, m


class DroneSpec(StrictModel):
    name: str
    role: Literal["leader", "follower"]
    vehicle: str  # key into Scenario.vehicles


# --- the robot, its pad and the tag (swarmhive.sim.robot) ---------------------------------------


class TagSpec(StrictModel):
    family: Literal["tag36h11"] = "tag36h11"
    tag_id: int = Field(0, ge=0, le=586)
    # Edge of the black square, what AprilTag calls tag_size (DESIGN.md section 2): 16.6 cm.
    size_m: PositiveFloat = 0.166
    # The tag stands upright at the pad's front edge, facing backward (-x of the platform).
    position_m: Vector3 = (0.48, 0.0, 0.11)  # tag centre in the platform frame (pad surface z=0)


class PadSpec(StrictModel):
    height_m: PositiveFloat = 0.70  # pad surface above the floor (paper, section III-C)
    # The pad holds three drones side by side (paper, Fig. 4a) and the upright tag at its front
    # edge: 0.5 m puts the tag far enough ahead of the leader's camera to stay in view from the
    # tracking height down to about 8 cm above the pad (README, "Geometry of the pad").
    radius_m: PositiveFloat = 0.50
    layout: Literal["delta", "line", "disc", "grid"] = "delta"
    slot_spacing_m: PositiveFloat = 0.28  # centre to centre: 9 cm clearance leader-follower
    # A drone whose centre touches down farther than radius_m - edge_margin_m from the pad
    # centre tips over the edge (sim.contact): about half a Crazyflie's body radius.
    edge_margin_m: NonNegativeFloat = 0.03
    # Explicit slots (x, y) in the platform frame override `layout` when given.
    slots_xy: list[tuple[float, float]] | None = None


class RobotPath(StrictModel):
    kind: Literal["stationary", "line", "arc", "circle", "s_curve", "stop_and_go"] = "line"
    speed_mps: NonNegativeFloat = 0.0
    accel_mps2: PositiveFloat = 0.5  # acceleration limit of the differential drive
    radius_m: PositiveFloat = 2.0  # arc and circle
    s_curve_amplitude_m: PositiveFloat = 1.0
    s_curve_wavelength_m: PositiveFloat = 6.0
    stop_period_s: PositiveFloat = 4.0  # stop-and-go: drive, then stop, each this long
    start_delay_s: NonNegativeFloat = 0.0
    arc_angle_rad: PositiveFloat = 1.5708  # arc: turn left this much on radius_m, then straight


class RobotSpec(StrictModel):
    body_radius_m: PositiveFloat = 0.50  # the cylinder under the pad (paper, section III-C)
    wheel_base_m: PositiveFloat = 0.40
    path: RobotPath = RobotPath()


# --- the leader's camera and vision (swarmhive.vision, swarmhive.sim.render) -------------------


class CameraSpec(StrictModel):
    # Raspberry Pi Camera v2.1 in its 640x480 mode (paper, section IV; datasheet FoV).
    width_px: int = Field(640, gt=0)
    height_px: int = Field(480, gt=0)
    fps: PositiveFloat = 30.0
    hfov_deg: Annotated[float, Field(gt=0, lt=180)] = 62.2
    vfov_deg: Annotated[float, Field(gt=0, lt=180)] = 48.8
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    pitch_down_deg: float = 10.0  # optical axis below the body's forward axis
    exposure_s: PositiveFloat = 0.008
    noise_std: NonNegativeFloat = 2.0  # sensor noise, grey levels (0-255)
    defocus_sigma_px: NonNegativeFloat = 0.0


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
    threads: int = Field(1, ge=1)
    roi_margin_px: int = Field(40, ge=0)
    max_predicted_frames: int = Field(5, ge=0)  # flow keeps the track this many frames
    max_range_m: PositiveFloat = 6.0  # pose gate: detections beyond are rejected
    latency: LatencyModel = LatencyModel()


# --- sensors and links (swarmhive.sim.mocap, swarmhive.sim.link) --------------------------------


class MocapSpec(StrictModel):
    rate_hz: PositiveFloat = 100.0
    position_noise_m: NonNegativeFloat = 0.0005  # Vicon Vantage: sub-millimetre
    attitude_noise_rad: NonNegativeFloat = 0.002
    latency_s: NonNegativeFloat = 0.005
    dropout_prob: Probability = 0.0


class LinkSpec(StrictModel):
    command_rate_hz: PositiveFloat = 50.0  # ground station -> Crazyflies
    command_latency_s: NonNegativeFloat = 0.005
    command_drop_prob: Probability = 0.0


# --- wind (swarmhive.sim.wind) -----------------------------------------------------------------


class WindSpec(StrictModel):
    mean_mps: Vector3 = (0.0, 0.0, 0.0)
    gust_intensity_mps: NonNegativeFloat = 0.0  # Dryden sigma
    gust_length_scale_m: PositiveFloat = 10.0


# --- the planner (swarmhive.planning) ----------------------------------------------------------


class PlannerSpec(StrictModel):
    xi: PositiveFloat = 1.0  # attraction scale (paper eq. 4)
    eta: NonNegativeFloat = 0.002  # repulsion scale (paper eq. 5)
    d0_m: PositiveFloat = 0.25  # radius of influence, on clearance between bodies
    safety_clearance_m: NonNegativeFloat = 0.03
    max_velocity_mps: PositiveFloat = 1.0
    max_accel_mps2: PositiveFloat = 3.0
    vertical_stretch: PositiveFloat = 1.0  # >1: ellipsoidal distance against downwash
    # (m/s) per unit of force. With xi = 1 the attraction alone gives v = -2 xi k (p - g), a
    # first-order approach at 2 xi k = 2 1/s: the bandwidth of the onboard position loop
    # (ControllerGains.kp_pos = 2 1/s), so the modelled point never outruns what the drone tracks.
    velocity_gain: PositiveFloat = 1.0
    max_lead_m: PositiveFloat = 0.15  # modelled point kept within this of the measured drone
    # Per pair, the radius of influence shrinks to the clearance the two goals will have, so
    # neighbouring slots closer than d0 do not push each other off (Ge & Cui's GNRON problem).
    goal_aware_influence: bool = True
    # Closing speed of a pair capped so both can stop, each braking at this share of max_accel.
    braking_accel_fraction: Annotated[float, Field(gt=0, le=1)] = 0.5
    # The drones' lag in following a velocity setpoint (s), which the braking cap allows for:
    # the onboard velocity loop (1 / kp_vel = 0.22 s) behind the attitude loop (1 / kp_att =
    # 0.125 s) and the 30 ms motors. Measured in flight: a Crazyflie told to reverse kept its
    # old velocity 0.25-0.3 s (mixed-fault seed 100, static). 0.15 s left contacts on the
    # circle and among ten drones (one trial in 20 each); 0.3 s none. 0 = instant response.
    response_time_s: NonNegativeFloat = 0.3
    # The onboard position loop's gain (ControllerGains.kp_pos, 1/s): a position setpoint d
    # metres ahead of a drone adds kp_pos d to the velocity it flies, which the cap counts.
    tracking_gain_per_s: NonNegativeFloat = 2.0
    oscillation_window_s: PositiveFloat = 1.0  # decay time of the force-reversal count
    oscillation_flips: PositiveFloat = 4.0  # reversals within the window that mean oscillating
    oscillation_damping: Annotated[float, Field(gt=0, le=1)] = 0.25  # gain factor; 1 = off
    local_min_speed_mps: PositiveFloat = 0.02  # slower than this, away from the goal: stalled
    local_min_goal_distance_m: PositiveFloat = 0.05
    local_min_time_s: PositiveFloat = 0.25  # stalled this long: a local minimum
    escape_gain: NonNegativeFloat = 2.0  # tangential push, times the attraction; 0 = off
    escape_hold_s: PositiveFloat = 1.0  # how long the push lasts once triggered


# --- the platform-state estimators (swarmhive.estimation) -------------------------------------


class EstimatorSpec(StrictModel):
    """Noise, gate and buffer settings of the platform-state estimators (DESIGN.md section 6)."""

    # White-noise acceleration PSD of the constant-velocity model, given as its square root in
    # m/s^2 per sqrt(Hz). The robot's acceleration limit is 0.5 m/s^2 and a 2 m circle at 1 m/s
    # needs 0.5 m/s^2 centripetal. 0.2 balances noise against lag on the synthetic line and
    # circle of tests/estimation (0.1: 19 cm/s velocity lag on the circle; 1.0: 26 cm/s noise).
    process_accel_std_mps2: PositiveFloat = 0.2
    # Same for the heading / yaw-rate filter: an S-curve of 1 m amplitude and 6 m wavelength at
    # 1 m/s needs about 1.2 rad/s^2. 0.5 let the heading lag 20 degrees behind the S-curve's
    # turns: the re-derived pad centre moved 10-20 cm and the leader lost the tag (s_curve seed
    # 15); 1.2 tracked them but its yaw-rate noise lost the tag on arrival over the circle
    # (seeds 0-1 at 6 s). 0.8 is the compromise both survive (probes: circle seeds 0-3 and
    # s_curve seeds 3, 4, 15 land; seed 15 with one drone at 23 cm).
    process_yaw_accel_std_rad_s2: PositiveFloat = 0.8
    # Tag position error, 1 sigma per axis: 0.4 cm at 2 m to 3-4 cm at 4 m (DESIGN.md section 6).
    measurement_std_m: PositiveFloat = 0.02
    predicted_measurement_std_m: PositiveFloat = 0.06  # optical-flow carried poses drift
    # The flow carries the tag's outline as an image-plane rigid motion: the heading it reports
    # is the last detection's, turned only in the image plane. Trusted like a detection's, a
    # run of them at close range turned a static pad's heading 36 degrees (line seed 4).
    predicted_measurement_yaw_std_rad: PositiveFloat = 0.3
    measurement_yaw_std_rad: PositiveFloat = 0.05  # about 3 degrees from the tag's rotation
    # When the mission gives a measurement's range r (camera to tag, m), its noise grows with it:
    # std = max(floor, slope (r - offset)) per axis, and the same for yaw. Fitted to the
    # simulated pipeline's pose errors (paper profile, 1.5 m/s, 4 trials, ~1100 fixes): the
    # worst axis is 0.3 / 0.7 / 2.0 / 2.9 / 4.4 / 5.2 cm at 0.55 / 1.25 / 2.25 / 2.75 / 4.25 /
    # 5.25 m; yaw 0.005 / 0.014 / 0.039 / 0.060 / 0.091 / 0.115 rad. The lateral error
    # is mostly the tag's yaw error times the 0.48 m lever arm from tag to pad centre.
    range_std_slope: NonNegativeFloat = 0.012  # m per m of range
    range_yaw_std_slope: NonNegativeFloat = 0.023  # rad per m of range
    range_std_offset_m: NonNegativeFloat = 0.5
    # Floors above the near-range RMS (0.3 cm, 0.005 rad): close in, the errors have heavy tails
    # (blurred or clipped tags during the descent, the leader's pose interpolated while it
    # turns) of 1-3 cm and 0.015-0.03 rad, which a 0.3 cm floor turns into gate rejections of
    # every good fix that follows one bad one, and a 0.005 rad yaw floor into yaw-rate jumps.
    range_std_floor_m: PositiveFloat = 0.01
    range_yaw_std_floor_rad: PositiveFloat = 0.02
    # Coordinated-turn prediction: rotate the velocity by the filtered yaw rate over each step
    # (estimation.kalman); False gives the plain constant-velocity model.
    coordinated_turn: bool = True
    # The pad rides on a ground robot: its height is a slow random walk with no vertical velocity
    # (this PSD, m^2/s: 5 cm drift per sqrt(s)). With a free vertical velocity a few pitched tag
    # poses gave the height a 0.3 m/s rate that 0.5 s of extrapolation turned into a pad 24 cm
    # too high, and motors cut 30 cm in the air (fast, 4.2 m/s). False: constant velocity in z.
    level_platform: bool = True
    process_height_psd_m2_s: PositiveFloat = 0.0025
    # A differential drive moves along its heading: above this speed (m/s) each accepted fix
    # also updates the heading with the direction of the filtered velocity (error: sigma_v
    # across it / speed, inflated threefold, at least 0.03 rad). The tag's own yaw from a
    # near-frontal view can be 20-30 degrees off for a few frames (fast, 4.2 m/s); the velocity
    # comes from the fixes' positions and does not share that error. Not below 0.8 m/s (and
    # only when the speed is 5 sigma clear of zero): the fixes' centres are re-derived with
    # the filtered heading, so at low speed velocity noise would turn the heading, the heading
    # the centres, and the centres the velocity (a static pad ran off 40 cm at 0.3 m/s).
    # None: off.
    heading_from_velocity_min_speed_mps: PositiveFloat | None = 0.8
    # Innovation gates, NIS against chi-square at p = 0.999: 3 dof 16.27, 1 dof 10.83.
    gate_nis_position: PositiveFloat = 16.27
    gate_nis_yaw: PositiveFloat = 10.83
    max_consecutive_rejections: int = Field(5, ge=1)  # then re-initialise on the measurement
    # Measurements this much older than the newest are too late to apply (PX4: 0.02-0.25 s lag;
    # our Pi latency is about 0.045 s plus spikes).
    lag_buffer_s: PositiveFloat = 0.5
    max_prediction_s: PositiveFloat = 1.0  # the estimate is invalid this long after the last fix
    # Descend only when the horizontal 1-sigma error is under this (the 4.5 cm RMSE target).
    confidence_std_m: PositiveFloat = 0.05
    velocity_filter_tau_s: PositiveFloat = 0.2  # hold-last: low-pass of finite-difference speed


# --- the mission (swarmhive.mission) -----------------------------------------------------------


class MissionSpec(StrictModel):
    control_rate_hz: PositiveFloat = 50.0
    takeoff_height_m: PositiveFloat = 1.0
    track_height_above_pad_m: PositiveFloat = 0.20
    landing_threshold_m: PositiveFloat = 0.10  # horizontal, every drone to its goal
    abort_threshold_m: PositiveFloat = 0.25  # during descent: beyond it, climb back to track
    descent_rate_mps: PositiveFloat = 0.25
    touchdown_height_m: NonNegativeFloat = 0.07  # motors cut this far above the pad
    tag_lost_timeout_s: PositiveFloat = 1.0
    max_search_retries: int = Field(3, ge=0)
    search_timeout_s: PositiveFloat = 20.0
    time_limit_s: PositiveFloat = 60.0
    safe_landing_offset_m: Vector3 = (-2.0, 0.0, 0.0)  # from the swarm, away from the robot


class MethodSpec(StrictModel):
    """How the ground station turns tag detections into the swarm's goals (swarmhive.mission)."""

    estimator: Literal["hold_last", "kalman"] = "hold_last"
    # Velocity the planner is told the goal moves at: none, from differences of consecutive
    # tag-derived poses (no extrapolation of the position), or the estimator's state.
    goal_velocity: Literal["none", "finite_difference", "estimate"] = "finite_difference"
    predict_to_now: bool = False  # latency compensation: goals at the present, not capture time
    # Aim this far ahead of the present (s), to cover the command link and the drones' tracking
    # lag. Not the fall after the motor cut: a falling drone keeps the pad's horizontal velocity.
    lead_s: NonNegativeFloat = 0.0
    descend_when_confident: bool = False  # also require the estimator's covariance under bound
    confidence_std_m: PositiveFloat = 0.05
    # The leader yaws toward the tag while far from its slot (the platform's heading near it):
    # on curves the heading does not point from the approaching leader to the pad.
    look_at_tag: bool = False
    # Descend only once every drone also moves with its slot within this speed (m/s); None: off.
    settle_speed_mps: PositiveFloat | None = None
    # The leader's share of each leader-follower avoidance, against a follower's 1 (the
    # planner's yield weights): below 1 the leader has right of way, so a follower swinging
    # round to its slot does not push the one drone with the camera off its track. 0 made a
    # follower the leader was closing on take it all, more than it could accelerate (static
    # seed 3: contact); 0.25 let followers push the leader off the tag on the circle (80 % over
    # 20); 0.1: no contact in 20 static and 20 circle trials. 1 is the paper's equal split.
    leader_yield_weight: Annotated[float, Field(ge=0, le=1)] = 1.0
    # While the tag is lost (HOLD, SEARCH), aim at the estimator's prediction of the platform
    # for up to this long after the last fix (s), instead of the last estimate: a moving robot
    # is searched for where it will be, not where it was. 0: off (the paper's behaviour).
    coast_when_lost_s: NonNegativeFloat = 0.0
    # Approach in an opened formation: each follower's offset from the leader is scaled by
    # 1 + approach_spread while the leader is farther than approach_spread_range_m (plus the
    # landing threshold) from its slot, closing linearly to the pad's own layout as the leader
    # arrives. The swarm converges at speed with wide gaps and closes up only at the pad,
    # where it moves with it. 0: off (the paper's fixed slots).
    approach_spread: NonNegativeFloat = 0.0
    approach_spread_range_m: PositiveFloat = 1.0


def _default_methods() -> dict[str, MethodSpec]:
    return {
        "paper": MethodSpec(),
        "predictive": MethodSpec(estimator="kalman", goal_velocity="estimate",
                                 predict_to_now=True,
                                 descend_when_confident=True, look_at_tag=True,
                                 # 0.15 m/s drifts 9 cm over the 0.6 s descent from 0.2 m
                                 settle_speed_mps=0.15, leader_yield_weight=0.1,
                                 # a 2 m circle at 1 m/s turns 120 degrees in 5 s: the
                                 # coordinated-turn prediction still has it within ~0.3 m
                                 coast_when_lost_s=5.0, approach_spread=1.0),
    }


class SwarmStart(StrictModel):
    """Where the swarm sits at t=0, on the floor behind the robot."""

    distance_behind_m: tuple[float, float] = (2.0, 4.0)  # drawn per trial (paper: up to 4 m)
    lateral_jitter_m: NonNegativeFloat = 0.3
    spacing_m: PositiveFloat = 0.5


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
    # error gives the paper's static landing RMSE (4.4 cm, Table I). See README, calibration.
    touchdown_scatter_m_per_mps: NonNegativeFloat = 0.024
    pad_friction: PositiveFloat = 0.5  # feet on the pad: a sliding drone stops in v^2 / 2 mu g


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


class Scenario(StrictModel):
    name: str = "paper"
    description: str = ""
    vehicles: dict[str, VehicleType]
    controllers: dict[str, ControllerGains] = {}
    drones: list[DroneSpec]
    start: SwarmStart = SwarmStart()
    robot: RobotSpec = RobotSpec()
    pad: PadSpec = PadSpec()
    tag: TagSpec = TagSpec()
    camera: CameraSpec = CameraSpec()
    vision: VisionSpec = VisionSpec()
    mocap: MocapSpec = MocapSpec()
    link: LinkSpec = LinkSpec()
    wind: WindSpec = WindSpec()
    planner: PlannerSpec = PlannerSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    mission: MissionSpec = MissionSpec()
    sim: SimSpec = SimSpec()
    faults: FaultSpec = FaultSpec()
    methods: dict[str, MethodSpec] = Field(default_factory=_default_methods)

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        names = [d.name for d in self.drones]
        if len(set(names)) != len(names):
            raise ValueError("drone names must be unique")
        if sum(d.role == "leader" for d in self.drones) != 1:
            raise ValueError("exactly one drone must have role 'leader'")
        for i, drone in enumerate(self.drones):
            if drone.vehicle not in self.vehicles:
                raise ValueError(f"drones.{i}.vehicle: unknown vehicle type {drone.vehicle!r}")
        return self

    @model_validator(mode="after")
    def _physically_possible(self) -> Scenario:
        # A pad too small for the swarm, or slots that overlap, found by the planner's own
        # slot layout (planning.pad_slots), imported here so that a bad file fails at load time.
        from swarmhive.planning.formation import pad_slots

        radii = [self.vehicles[d.vehicle].body_radius_m for d in self.drones]
        if self.pad.slots_xy is not None:
            if len(self.pad.slots_xy) != len(self.drones):
                raise ValueError(f"pad.slots_xy: {len(self.pad.slots_xy)} slots for "
                                 f"{len(self.drones)} drones")
        else:
            try:
                pad_slots(len(self.drones), self.pad.layout, self.pad.slot_spacing_m,
                          self.pad.radius_m, radii)
            except ValueError as err:
                raise ValueError(f"pad: {err}") from None
        speed, top = self.robot.path.speed_mps, self.planner.max_velocity_mps
        if speed > top:
            raise ValueError(f"robot.path.speed_mps: {speed:g} m/s is faster than the drones "
                             f"can follow (planner.max_velocity_mps {top:g} m/s)")
        n, faults = len(self.drones), self.faults
        for name in ("mocap_dropout_drone", "mocap_freeze_drone", "follower_link_loss_drone",
                     "weak_motor_drone"):
            index = getattr(faults, name)
            if index is not None and index >= n:
                raise ValueError(f"faults.{name}: drone index {index} but only {n} drones")
        pair = faults.mocap_swap_drones
        if pair is not None and (max(pair) >= n or min(pair) < 0 or pair[0] == pair[1]):
            raise ValueError(f"faults.mocap_swap_drones: {list(pair)} is not two different "
                             f"drones of {n}")
        return self

    @property
    def leader_index(self) -> int:
        return next(i for i, d in enumerate(self.drones) if d.role == "leader")

    def controller_for(self, vehicle: str) -> ControllerGains:
        return self.controllers.get(vehicle, ControllerGains())

    def with_overrides(self, **dotted: Any) -> Scenario:
        """A copy with dotted-path overrides, e.g. `{"robot.path.speed_mps": 1.5}`, validated."""
        document = self.model_dump(mode="python")
        for path, value in dotted.items():
            node = document
            *parents, leaf = path.split(".")
            for key in parents:
                node = node[key]
            node[leaf] = value
        return parse_scenario(document)


def _format_error(err: ValidationError) -> str:
    first = err.errors()[0]
    # A key may be any string in a document: one that would break the line is shown quoted.
    parts = [str(part) if str(part).isprintable() and str(part) else ascii(str(part))
             for part in first["loc"]]
    location = ".".join(parts) or "scenario"
    message = " ".join(first["msg"].split())
    if first["type"] == "extra_forbidden":
        message = "unknown key (check the spelling)"
    elif message.startswith("Value error, "):
        message = message.removeprefix("Value error, ")
        if not first["loc"] and ": " in message:
            return message  # a whole-scenario check that names its own field
    return f"{location}: {message}"


def parse_scenario(document: Any) -> Scenario:
    """Validate a scenario document (a dict). Raises ScenarioError with one line."""
    if not isinstance(document, dict):
        raise ScenarioError("scenario: the document must be a mapping of keys to values")
    try:
        return Scenario.model_validate(document)
    except ValidationError as err:
        raise ScenarioError(_format_error(err)) from None


def default_scenario_text() -> str:
    return resources.files("swarmhive.scenarios").joinpath("paper.yaml").read_text()


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in `swarmhive/scenarios/` (e.g. "paper", "circle")."""
    return sorted(entry.name.removesuffix(".yaml")
                  for entry in resources.files("swarmhive.scenarios").iterdir()
                  if entry.name.endswith(".yaml"))


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario file, or the embedded paper scenario when `path` is None.

    A bare name that is no file on disk (no suffix, no folder: `circle`) names a shipped
    scenario, `swarmhive/scenarios/<name>.yaml`; a file of that name in the working folder wins.
    """
    name = str(path) if path is not None else None
    if (name is not None and not Path(name).exists() and Path(name).name == name
            and Path(name).suffix == "" and name in shipped_scenarios()):
        text = resources.files("swarmhive.scenarios").joinpath(f"{name}.yaml").read_text()
        where = f"{name}.yaml"
    elif path is None:
        text = default_scenario_text()
        where = "paper.yaml"
    else:
        where = str(path)
        try:
            text = Path(path).read_text()
        except OSError as err:
            raise ScenarioError(f"{where}: cannot read the file ({err.strerror})") from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{where}: not valid YAML{line}") from None
    return parse_scenario(document)
