"""What the ground station is configured with (issue 14): mission, methods, planner, estimator,
the pad, tag and camera geometry, and the declared prior on the platform. Nothing here describes
the simulated world."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from swarmhive.config.base import (
    FiniteFloat,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    Vector3,
    check_range,
)
from swarmhive.config.vehicles import DroneSpec, VehicleType

# Bounds of the camera and the control rate (issue 15): outside them a trial crashes the
# process or flies nonsense.
MIN_CAMERA_PX = 16
MIN_CAMERA_FPS = 1.0
MAX_CAMERA_FPS = 1000.0
MIN_TAG_PX = 16
TAG_RESOLVE_RANGE_M = 1.0
MIN_CONTROL_RATE_HZ = 2.0
MAX_CONTROL_RATE_HZ = 100.0

# --- the robot, its pad and the tag (swarmhive.sim.robot) ---------------------------------------


class TagSpec(StrictModel):
    family: Literal["tag36h11"] = "tag36h11"
    tag_id: int = Field(0, ge=0, le=586)
    # Edge of the black square, what AprilTag calls tag_size (docs/architecture.md): 16.6 cm.
    size_m: PositiveFloat = 0.166
    # The tag stands upright at the pad's front edge, facing backward (-x of the platform).
    position_m: Vector3 = (0.48, 0.0, 0.11)  # tag centre in the platform frame (pad surface z=0)


class PadSpec(StrictModel):
    height_m: PositiveFloat = 0.70  # pad surface above the floor (paper, section III-C)
    # The pad holds three drones side by side (paper, Fig. 4a) and the upright tag at its front
    # edge: 0.5 m puts the tag far enough ahead of the leader's camera to stay in view from the
    # tracking height down to about 8 cm above the pad (docs/simulation.md).
    radius_m: PositiveFloat = 0.50
    layout: Literal["delta", "line", "disc", "grid"] = "delta"
    slot_spacing_m: PositiveFloat = 0.28  # centre to centre: 9 cm clearance leader-follower
    # A drone whose centre touches down farther than radius_m - edge_margin_m from the pad
    # centre tips over the edge (sim.contact): about half a Crazyflie's body radius.
    edge_margin_m: NonNegativeFloat = 0.03
    # Explicit slots (x, y) in the platform frame override `layout` when given.
    slots_xy: list[tuple[float, float]] | None = None


# --- the leader's camera and vision (swarmhive.vision, swarmhive.sim.render) -------------------


Distortion = tuple[float, float, float, float, float]  # k1, k2, p1, p2, k3 (OpenCV)
NO_DISTORTION: Distortion = (0.0, 0.0, 0.0, 0.0, 0.0)


class BoardSpec(StrictModel):
    """The ChArUco board a camera was calibrated with (vision.calibration): squares across
    and down, the printed square and marker edges, the ArUco dictionary (cv2.aruco's name)."""

    # 11 x 8 squares of 25 mm fit A4 (27.5 x 20 cm) and give 70 corners a view: on rendered
    # views, 12 of them pinned the principal point to 0.2-0.25 px (1 sigma), where a 7 x 5
    # board's 24 corners left it at 0.5-0.6 px (tests/vision/test_calibration.py's views).
    squares_x: int = Field(11, ge=3)
    squares_y: int = Field(8, ge=3)
    square_m: PositiveFloat = 0.025
    marker_m: PositiveFloat = 0.018
    dictionary: str = "DICT_5X5_100"

    @model_validator(mode="after")
    def _marker_inside_square(self) -> BoardSpec:
        if self.marker_m >= self.square_m:
            raise ValueError(f"marker_m: {self.marker_m:g} m is not smaller than the square "
                             f"({self.square_m:g} m)")
        return self


class CameraCalibration(StrictModel):
    """A calibrated camera, what `swarmhive camera calibrate` writes: the image size it was
    calibrated at, the camera matrix (focal lengths and principal point, OpenCV pixels: a
    pixel's centre at integer coordinates), the distortion, and how well it fitted."""

    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)
    fx_px: PositiveFloat
    fy_px: PositiveFloat
    cx_px: FiniteFloat
    cy_px: FiniteFloat
    distortion: Distortion = NO_DISTORTION
    rms_px: NonNegativeFloat | None = None  # RMS reprojection error of the fit
    views: int | None = Field(None, ge=1)  # board views the fit used
    board: BoardSpec | None = None


def read_camera_file(path: str | Path) -> dict[str, Any]:
    """The mapping a camera file holds (YAML, read as a scenario file is), for
    `CameraSpec.calibration`. Raises ValueError with one line; the caller names the field."""
    from swarmhive.config.loading import parse_yaml  # loading imports this module

    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"the camera file {path} is not a text file") from None
    except OSError as err:
        raise ValueError(f"cannot read the camera file {path} ({err.strerror})") from None
    document = parse_yaml(text, f"the camera file {path}")
    if not isinstance(document, dict):
        raise ValueError(f"the camera file {path} is not a mapping of keys to values")
    return document


class CameraSpec(StrictModel):
    # Raspberry Pi Camera v2.1 in its 640x480 mode (paper, section IV; datasheet FoV).
    width_px: int = Field(640, gt=0)
    height_px: int = Field(480, gt=0)
    fps: PositiveFloat = 30.0
    hfov_deg: Annotated[float, Field(gt=0, lt=180)] = 62.2
    vfov_deg: Annotated[float, Field(gt=0, lt=180)] = 48.8
    distortion: Distortion = NO_DISTORTION
    pitch_down_deg: float = 10.0  # optical axis below the body's forward axis
    exposure_s: PositiveFloat = 0.008  # set on the camera: frames are stamped mid-exposure
    # A calibrated camera (`swarmhive camera calibrate`): a camera file's path (in a scenario
    # file, relative to it) or its mapping. Given, its matrix and distortion replace the ones
    # from hfov_deg / vfov_deg (principal point at the image centre) and `distortion`.
    calibration: CameraCalibration | None = None

    @field_validator("calibration", mode="before")
    @classmethod
    def _camera_file(cls, value: Any) -> Any:
        return read_camera_file(value) if isinstance(value, str | Path) else value

    @model_validator(mode="after")
    def _a_camera(self) -> CameraSpec:
        # Fewer pixels than this and the renderer cannot draw a frame (1x1: a crash) nor the
        # detector search one (its smallest region is 16 px); a frame cannot be exposed
        # longer than it lasts.
        for name in ("width_px", "height_px"):
            check_range(name, getattr(self, name), low=MIN_CAMERA_PX, unit="px")
        check_range("fps", self.fps, MIN_CAMERA_FPS, MAX_CAMERA_FPS)
        if self.exposure_s > 1.0 / self.fps:
            raise ValueError(f"exposure_s: {self.exposure_s:g} s is longer than a frame at "
                             f"{self.fps:g} fps ({1.0 / self.fps:.3g} s)")
        calibration = self.calibration
        if calibration is not None:
            # A matrix is only valid at the size it was calibrated at (a binned or cropped
            # mode moves the principal point and scales the focal lengths).
            size = (calibration.width_px, calibration.height_px)
            if size != (self.width_px, self.height_px):
                raise ValueError(f"calibration: calibrated at {size[0]}x{size[1]} px, the "
                                 f"camera is {self.width_px}x{self.height_px} (set width_px "
                                 "and height_px to the calibrated size)")
            if self.distortion != NO_DISTORTION:
                raise ValueError("distortion: given beside calibration, which has its own "
                                 "(drop one)")
        return self

    @property
    def focal_px(self) -> tuple[float, float]:
        """(fx, fy) in pixels: calibrated, else from the field of view, f = (size / 2) /
        tan(fov / 2)."""
        if self.calibration is not None:
            return self.calibration.fx_px, self.calibration.fy_px
        return (self.width_px / (2 * math.tan(math.radians(self.hfov_deg) / 2)),
                self.height_px / (2 * math.tan(math.radians(self.vfov_deg) / 2)))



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
    """Noise, gate and buffer settings of the platform-state estimators (PX4 and ArduPilot
    precision landing, docs/methods.md)."""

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
    # Tag position error, 1 sigma per axis: 0.4 cm at 2 m to 3-4 cm at 4 m (docs/benchmarks.md).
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
    # A detection's heading noise is at least this times its quad's corner residual (RMS px
    # off the tag's square under its pose, vision.corner_residual_px). Whole tags give under
    # 0.25 px (at most 0.0125 rad here, below the floor); a tag cut by the frame's edge gave
    # 0.9-4 px with yaws up to 0.09 rad per px off (fast, dev seed 4200). 0: off.
    yaw_std_per_corner_residual_rad_px: NonNegativeFloat = 0.05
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
    # The tag's yaw error has heavy tails: close in (under 0.7 m, the track before a descent)
    # it is within 0.002 rad in most frames and 0.06-0.2 rad off in one of ten (fast, 4.2-5
    # m/s, dev seed 4200). Inside the gate it is taken as Student-t with this many degrees of
    # freedom about measurement_yaw_std: a yaw beyond 1 sigma of its innovation counts for
    # less the farther off it is. None: Gaussian.
    yaw_noise_dof: PositiveFloat | None = 4.0
    # Detections in a row whose heading evidence (the tag's yaw and the direction of motion)
    # the gates all refused; then the heading restarts on the latest (HeadingFilter).
    max_consecutive_heading_refusals: int = Field(3, ge=1)
    # Refused fixes in a row; then the filter restarts on their track (estimation.kalman).
    max_consecutive_rejections: int = Field(5, ge=1)
    # Measurements this much older than the newest are too late to apply (PX4: 0.02-0.25 s lag;
    # our Pi latency is about 0.045 s plus spikes).
    lag_buffer_s: PositiveFloat = 0.5
    max_prediction_s: PositiveFloat = 1.0  # the estimate is invalid this long after the last fix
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
    # The mission finishes only once the last drone cut has been sent the cut for this long
    # (s): a cut is a command like any other, and a link drops some. One held-out trial's
    # leader lost both cut packets the loop sent before it ended and hovered over the pad
    # with its motors on. 0.5 s is 25 packets at 50 Hz.
    cut_repeat_s: NonNegativeFloat = 0.5
    tag_lost_timeout_s: PositiveFloat = 1.0
    max_search_retries: int = Field(3, ge=0)
    search_timeout_s: PositiveFloat = 20.0
    time_limit_s: PositiveFloat = 60.0
    safe_landing_offset_m: Vector3 = (-2.0, 0.0, 0.0)  # from the swarm, away from the robot
    # An abort lands where the robot's predicted track over this long passes farthest.
    abort_clear_horizon_s: NonNegativeFloat = 5.0
    # While the tag is lost (HOLD) the swarm climbs this much above where it is (or the
    # tracking height), to widen the camera's view.
    hold_climb_m: NonNegativeFloat = 0.3
    # Searching with a last estimate: the leader stands off this far behind the pad's last
    # known (or predicted) centre, along its heading, this high above the pad: the forward
    # camera sees the upright tag from there, not from over the pad.
    search_standoff_m: NonNegativeFloat = 1.2
    search_height_above_pad_m: NonNegativeFloat = 0.4
    # The leader's slow scan while it looks for the tag (rad/s): one turn in 16 s, by the
    # spin with no estimate and by a coasting search.
    search_yaw_rate_rad_s: PositiveFloat = 0.4
    # A coasting search looks at the prediction this long, then scans.
    search_scan_after_s: NonNegativeFloat = 2.0
    # The spiral search (MethodSpec.search_pattern "spiral"): while the tag has never been
    # seen, the leader flies out along its take-off heading to search_spiral_start_m from the
    # take-off centre (the mean of where the drones took off), then around it
    # counter-clockwise, the spiral widening by search_spiral_spacing_m a turn, looking
    # outward, at search_spiral_height_m above the floor it took off from, at
    # search_speed_mps (the fastest drone of the formation). Every drone's goal stays within
    # search_radius_m of the take-off centre: set it inside the lab's geofence (a lab flight
    # refuses a radius that reaches out of it). A tag faces backward from the robot: a camera
    # turning on the spot sees it only while the robot is ahead of the swarm driving away;
    # the spiral carries the camera round the take-off area to where a tag faces it.
    search_radius_m: PositiveFloat = 2.0
    search_speed_mps: PositiveFloat = 1.0
    search_spiral_height_m: PositiveFloat = 1.0
    search_spiral_start_m: NonNegativeFloat = 0.5
    search_spiral_spacing_m: NonNegativeFloat = 1.0
    # The spiral turns no faster than this (rad/s), near its centre where the speed alone would
    # whirl the camera: at 1 rad/s the tag's image smears 4.7 px in the camera's 8 ms exposure.
    search_max_turn_rate_rad_s: PositiveFloat = 1.0
    # A descent starts only while the newest decoded (not flow-carried) fix of the tag is at
    # most this old (s): the optical flow carries the tag's outline between detections, and
    # poses it carries drift; a descent begun on them lands where the drift says. 0.25 s is
    # the Pi's full-frame latency (~45 ms) plus a few frames at 30 fps.
    descent_fix_max_age_s: PositiveFloat = 0.25
    # Below this over the pad a lost tag no longer aborts the descent: the swarm finishes it.
    commit_height_m: NonNegativeFloat = 0.12
    # A descent (not yet committed) climbs back to TRACK once the estimate's 1-sigma exceeds
    # this times the method's confidence bound; between 1 and this factor it goes on.
    unsure_factor: Annotated[float, Field(ge=1)] = 2.0
    # While the swarm flies over the robot but is not landing, no setpoint is lower than this
    # share of the tracking height above the pad: the APF cannot press a drone into the pad.
    floor_share_of_track_height: Annotated[float, Field(ge=0, le=1)] = 0.5
    # The descent's setpoints end this far below the pad surface, so the drones press onto it.
    descent_below_pad_m: NonNegativeFloat = 0.05
    # An abort's drones descend once within this (horizontal) of their safe spot.
    abort_arrival_m: PositiveFloat = 0.15
    # The leader yaws toward the tag while farther than look_at_tag_far_m from its slot and
    # along the platform's heading within look_at_tag_near_m, blending in between.
    look_at_tag_near_m: NonNegativeFloat = 0.3
    look_at_tag_far_m: PositiveFloat = 1.0
    # Drone velocities (the settle check, the braking cap) are differences of mocap poses
    # this far apart, ending at each drone's newest frame; unknown while a newest frame is
    # older than velocity_max_age_s (a dropout).
    velocity_baseline_s: PositiveFloat = 0.04
    velocity_max_age_s: PositiveFloat = 0.06
    # The flight loop ends this long after time_limit_s: room for an abort's safe landing.
    abort_landing_margin_s: NonNegativeFloat = 40.0
    # Without ground truth (a lab), a cut drone whose last pose is this close to the pad's
    # height rests on the pad.
    on_pad_height_tolerance_m: PositiveFloat = 0.1

    @model_validator(mode="after")
    def _control_rate(self) -> MissionSpec:
        # Slower than 2 Hz a stock Crazyflie levels out between two setpoints (its commander
        # watchdog: 0.5 s); faster than 100 Hz outruns the onboard position loop, which flies
        # one setpoint per 10 ms, and the slowest simulator (SimSpec.rate_hz, 100 Hz or more).
        check_range("control_rate_hz", self.control_rate_hz, MIN_CONTROL_RATE_HZ,
                    MAX_CONTROL_RATE_HZ, "Hz")
        return self

    @model_validator(mode="after")
    def _spiral_inside_its_radius(self) -> MissionSpec:
        if self.search_spiral_start_m >= self.search_radius_m:
            raise ValueError(f"search_spiral_start_m: {self.search_spiral_start_m:g} m is not "
                             f"inside search_radius_m ({self.search_radius_m:g} m)")
        return self

    @model_validator(mode="after")
    def _look_at_tag_blend(self) -> MissionSpec:
        if self.look_at_tag_far_m <= self.look_at_tag_near_m:
            raise ValueError("mission.look_at_tag_far_m: must be larger than look_at_tag_near_m")
        return self


class ImmSpec(StrictModel):
    """The interacting-multiple-model platform estimator's modes (swarmhive.estimation.imm):
    constant velocity, constant acceleration, coordinated turn and stationary, on the
    horizontal position; the height and the heading are filtered as in the Kalman estimator."""

    # Constant-velocity and coordinated-turn modes: white acceleration (m/s^2 per sqrt(Hz)),
    # as EstimatorSpec.process_accel_std_mps2: noise on a steady drive, not its manoeuvres.
    cv_accel_std_mps2: PositiveFloat = 0.2
    # Constant-acceleration mode: white jerk (m/s^3 per sqrt(Hz)). A differential drive reaches
    # its 2-2.5 m/s^2 brake within a few tenths of a second (jerk of order 5-10 m/s^3).
    ca_jerk_std_mps3: PositiveFloat = 3.0
    # Stationary mode: a parked robot's pad wanders only by the tag's pose noise; this random
    # walk (m per sqrt(s)) keeps the mode from being certain to the millimetre.
    stationary_walk_m_per_sqrt_s: PositiveFloat = 0.005
    # Mean time the robot stays in one mode (s): the Markov switching probability over dt is
    # 1 - exp(-dt / sojourn), shared evenly among the other modes.
    mode_sojourn_s: PositiveFloat = 3.0
    # The reported estimate (and its prediction to touchdown) mixes only the modes at least
    # this probable: a mode the fixes have ruled out should not widen the covariance.
    min_mode_probability: Annotated[float, Field(ge=0, lt=0.25)] = 0.02


class MethodSpec(StrictModel):
    """How the ground station turns tag detections into the swarm's goals (swarmhive.mission)."""

    estimator: Literal["hold_last", "kalman", "imm"] = "hold_last"
    imm: ImmSpec = ImmSpec()  # the IMM estimator's modes, when `estimator` is "imm"
    # Velocity the planner is told the goal moves at: none, from differences of consecutive
    # tag-derived poses (no extrapolation of the position), or the estimator's state.
    goal_velocity: Literal["none", "finite_difference", "estimate"] = "finite_difference"
    predict_to_now: bool = False  # latency compensation: goals at the present, not capture time
    # Aim this far ahead of the present (s), to cover the command link and the drones' tracking
    # lag. Not the fall after the motor cut: a falling drone keeps the pad's horizontal velocity.
    lead_s: NonNegativeFloat = 0.0
    descend_when_confident: bool = False  # also require the estimator's covariance under bound
    confidence_std_m: PositiveFloat = 0.05
    # Judge that covariance at the predicted touchdown, not now: the estimate predicted over
    # the part of the descent flown on the prediction alone (below mission.commit_height_m, a
    # lost tag no longer aborts, then the fall after the cut), so a filter unsure which
    # manoeuvre the robot is in (the IMM's spread of modes) does not descend, or climbs back.
    confidence_at_touchdown: bool = False
    # The leader yaws toward the tag while far from its slot (the platform's heading near it):
    # on curves the heading does not point from the approaching leader to the pad.
    look_at_tag: bool = False
    # Descend only once every drone also moves with its slot within this speed (m/s); None: off.
    settle_speed_mps: PositiveFloat | None = None
    # ...and every drone's offset from its slot, carried on at its velocity relative to the
    # slot over the descent's uncorrected part (from the commit height to the fall onto the
    # pad, 0.3 s), within the landing threshold. A follower 10 cm out, drifting away from its
    # slot within settle_speed_mps, passed the threshold and landed 17-19 cm off: the planner
    # brings a drone back at a few cm/s, the descent lasts 0.5 s.
    settle_on_course: bool = False
    # The leader's share of each leader-follower avoidance, against a follower's 1 (the
    # planner's yield weights): below 1 the leader has right of way, so a follower swinging
    # round to its slot does not push the one drone with the camera off its track. 0 made a
    # follower the leader was closing on take it all, more than it could accelerate (static
    # seed 3: contact); 0.25 let followers push the leader off the tag on the circle (80 % over
    # 20); 0.1: no contact in 20 static and 20 circle trials. 1 is the paper's equal split.
    leader_yield_weight: Annotated[float, Field(ge=0, le=1)] = 1.0
    # The braking cap takes this many times the two drones' horizontal lags behind their
    # position setpoints, beyond tracking_lag_deadband_m each, off each pair's gap
    # (planning.apf). The cap plans the setpoints; a drone trailing its setpoint by the
    # planner's whole 15 cm leash (max_lead_m) in gusts is saturated and does not fly the
    # velocity it is told: two of them closed from 8-10 cm to contact in a quarter of a
    # second while their setpoints kept 8-13 cm apart. The deadband, half the leash, spares
    # the 6 cm a drone trails by at 4.2 m/s (fast). 0: off (the paper's cap).
    tracking_lag_margin: NonNegativeFloat = 0.0
    tracking_lag_deadband_m: NonNegativeFloat = 0.075
    # A drone trailing its setpoint beyond the deadband gives way less: its yield weight (the
    # leader's leader_yield_weight, a follower's 1) is scaled by 1 - excess / deadband, down to
    # this share, so the partner that can still follow takes the avoidance. A follower
    # saturated at the speed cap was told to give way to the leader and could not (contact
    # with the margin acting). 1: off (who yields does not depend on lag).
    tracking_lag_yield_floor: Annotated[float, Field(ge=0, le=1)] = 1.0
    # The margin and the yield count a drone's offset beyond its own exponential average over
    # this time constant (s): in steady wind the onboard loops hold a drone 8-13 cm behind its
    # setpoint for tens of seconds (ki_vel / kp_vel: 27 s) while it still answers every
    # command, and counting that offset pushed the pad's slots apart (wind's RMSE 4.16 ->
    # 4.76 cm). A gust that saturates a drone moves its offset within 1-2 s, and a drone held
    # at the planner's leash or told to fly at its speed cap (within a tenth of max_lead_m or
    # max_velocity_mps) counts its whole offset. 0: the whole offset counts.
    tracking_lag_steady_s: NonNegativeFloat = 0.0
    # The braking cap counts each drone's acceleration as its measured attitude tilts its
    # thrust (planning.apf: a pair whose closing speeds up closes c tau + a tau^2 / 2 over the
    # response time), not only its measured velocity: a follower tilted toward a braking
    # leader in a 3.6 m/s tailwind went on closing for 0.3 s after both were told to part
    # (held-out random 1000061000096: contact). False: the velocity alone (the paper's cap).
    brake_for_tilt: bool = False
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
    # ...and the leader counts as farther by this many seconds of the fastest drone's speed
    # relative to its slot beyond settle_speed_mps: a swarm still catching up with the pad
    # (tracking errors of 10-16 cm at 1.5-2 m/s) closes up only once it moves with it; the
    # pad's layout leaves 9 cm between bodies. Opened too wherever the swarm flies with the
    # prediction away from the pad (a search or hold after a loss). 0: off.
    approach_settle_s: NonNegativeFloat = 0.0
    # While tracking, move the formation's goals back along the platform's heading until the
    # leader's camera sees the tag's lower edge at least tag_view_margin_deg inside the frame,
    # level at the leader's measured height, with the tag where the robot can be at the
    # least (the estimate, or the last fix carried on as if it braked at the declared
    # platform.max_brake_mps2; mission.tag_view). A leader following a robot that brakes hard
    # pitches nose-up and drops the tag out of the bottom of its frame; a goal predicted past
    # a robot that stopped flies the camera over the tag. False: the paper's goals.
    keep_tag_in_view: bool = False
    tag_view_margin_deg: Annotated[float, Field(ge=0, lt=30)] = 2.0
    # During the descent, before any motor is cut, compare each decoded fix with where the
    # estimator's state at the descent's start predicts the pad (its own motion model: a
    # standing robot stays, a driving one drives on); `manoeuvre_fixes` fixes in a row farther
    # than this (m) mean the robot manoeuvred (drove off, braked, turned) and the swarm climbs
    # back to tracking height. A descent lasts 0.5 s: a robot driving off at 2 m/s^2 is 25 cm
    # away at the cut, out of the drones' reach. 1.5 cm: the fixes of descents on a standing,
    # straight, circling and windy robot stayed within 0.6 cm of the reference (4 flights, 62
    # fixes); from rest at 2 m/s^2 the robot is 1.5 cm on after 0.12 s. None: off (the
    # paper's descent).
    climb_on_manoeuvre_m: PositiveFloat | None = None
    manoeuvre_fixes: int = Field(2, ge=1)
    # The same test looking back before a descent begins (mission.recent_motion): the estimate
    # as it stood this long ago (s), carried on its own motion model, must have foreseen every
    # decoded fix since, never manoeuvre_fixes in a row farther than steady_limit_m. A descent
    # begun while the robot brakes, stops or changes its turn lands where the estimate carried
    # the pad. None: off.
    # 0.5 s (the descent's length) and 3 cm, twice the descent's own limit: the shipped line,
    # circle, stop-and-go and windy scenarios' descents start within 0.8 cm of the reference
    # (16 trials), the S-curve's within 1.5-3.3 cm (its turn rate changes; the descent's own
    # check climbs back from those), and 0.5 s into a 2 m/s^2 brake the pad is 25 cm off.
    steady_before_descent_s: PositiveFloat | None = None
    steady_limit_m: PositiveFloat = 0.03
    # A descent begins only with every live drone within this (m) of the tracking height: a
    # swarm that has just climbed back from a manoeuvre is still low, and a descent begun
    # there reaches the cut before a fix can show the next one. None: from any height.
    descend_from_track_height_m: PositiveFloat | None = None
    # Above mission.commit_height_m a descent goes on only while decoded fixes keep coming, each
    # within mission.descent_fix_max_age_s of the last: it climbs back to TRACK on a gap. A
    # robot braking under the descending swarm leaves the leader's view; with no fix the
    # estimate carried the stopped pad on at the speed it had, and the swarm committed to it
    # and cut its motors 50 cm past the robot. False: a descent begun goes on while the tag
    # is not lost (mission.tag_lost_timeout_s), the paper's rule.
    fresh_fix_until_commit: bool = False
    # mission.max_search_retries bounds the searches in a row that do not give the track back:
    # once the swarm has tracked the tag again this long (s), the retries spent are given
    # back. On a robot that stops every few seconds the leader loses the tag for a moment in
    # some of the brakes and finds it again each time; counted over the whole flight, three
    # such moments abort a landing the next stand would have made. The mission's
    # time_limit_s still bounds the flight. None: counted over the whole flight (the paper's).
    retries_back_after_track_s: PositiveFloat | None = None
    # A search finds the tag only on a fix captured after it began: not on one the swarm saw
    # for a moment while holding (the estimate is still fresh when the search starts, a
    # second after the loss), which tracks for the rest of the time-out on a tag that is
    # not in view and spends another retry when it runs out. False: any fresh estimate.
    found_needs_new_fix: bool = False
    # While the tag has never been seen: "spin" turns the leader on the spot at the take-off
    # point (mission.search_yaw_rate_rad_s); "spiral" flies the spiral around the take-off
    # area (mission.search_radius_m and the other search_spiral settings). The paper says
    # only that the leader "attempts to find the target" (section V): both methods may use
    # either. After a loss the search goes by the last estimate, whichever the pattern.
    search_pattern: Literal["spin", "spiral"] = "spin"

    @model_validator(mode="after")
    def _course_needs_a_settle_speed(self) -> MethodSpec:
        if self.settle_on_course and self.settle_speed_mps is None:
            raise ValueError("settle_on_course: it needs settle_speed_mps (the drift it carries "
                             "on is measured where the settling is)")
        return self

    @model_validator(mode="after")
    def _lag_yield_needs_a_deadband(self) -> MethodSpec:
        if self.tracking_lag_yield_floor < 1.0 and self.tracking_lag_deadband_m == 0.0:
            raise ValueError("tracking_lag_yield_floor: below 1 it needs "
                             "tracking_lag_deadband_m > 0 (the share falls over one deadband)")
        return self


def default_methods() -> dict[str, MethodSpec]:
    return {
        "paper": MethodSpec(),
        "predictive": MethodSpec(estimator="kalman", goal_velocity="estimate",
                                 predict_to_now=True,
                                 descend_when_confident=True, look_at_tag=True,
                                 # 0.15 m/s drifts 9 cm over the 0.6 s descent from 0.2 m
                                 settle_speed_mps=0.15, settle_on_course=True,
                                 leader_yield_weight=0.1,
                                 # a 2 m circle at 1 m/s turns 120 degrees in 5 s: the
                                 # coordinated-turn prediction still has it within ~0.3 m
                                 coast_when_lost_s=5.0, approach_spread=1.0, approach_settle_s=1.0,
                                 keep_tag_in_view=True,
                                 climb_on_manoeuvre_m=0.015, descend_from_track_height_m=0.03,
                                 steady_before_descent_s=0.5,
                                 retries_back_after_track_s=2.0, found_needs_new_fix=True,
                                 fresh_fix_until_commit=True,
                                 # 3 x the excess: no contact in the six re-flown gust
                                 # collisions (1 x the whole lag cost fast 1.3 cm)
                                 tracking_lag_margin=3.0, tracking_lag_yield_floor=0.1,
                                 tracking_lag_steady_s=5.0, brake_for_tilt=True,
                                 search_pattern="spiral"),
        # predictive with the IMM estimator, its confidence judged at touchdown
        # 1 sigma at touchdown within the 10 cm landing threshold (MissionSpec)
        "imm": MethodSpec(estimator="imm", goal_velocity="estimate", predict_to_now=True,
                          descend_when_confident=True, confidence_at_touchdown=True,
                          confidence_std_m=0.10,
                          look_at_tag=True, settle_speed_mps=0.15, settle_on_course=True,
                          leader_yield_weight=0.1,
                          coast_when_lost_s=5.0, approach_spread=1.0, approach_settle_s=1.0,
                          keep_tag_in_view=True,
                          climb_on_manoeuvre_m=0.015, descend_from_track_height_m=0.03,
                          steady_before_descent_s=0.5,
                          retries_back_after_track_s=2.0, found_needs_new_fix=True,
                          fresh_fix_until_commit=True,
                          tracking_lag_margin=3.0, tracking_lag_yield_floor=0.1,
                          tracking_lag_steady_s=5.0, brake_for_tilt=True,
                          search_pattern="spiral"),
    }




class PlatformPrior(StrictModel):
    """What the ground station is told about the robot it lands on: never read from the world.

    A lab declares its robot; the simulator's robot may drive faster or turn harder than
    declared, and the ground station must cope with what it sees."""

    # The paper's experiments drive at up to 1.5 m/s (paper, section V).
    max_speed_mps: NonNegativeFloat = 1.5
    max_yaw_rate_rad_s: PositiveFloat = 1.5  # a differential drive turning on the spot
    # The hardest brake the robot may make (m/s^2): where it can be at the least, some time
    # after the last fix (MethodSpec.keep_tag_in_view). The randomized scenarios brake at up
    # to 2.5 m/s^2.
    max_brake_mps2: PositiveFloat = 2.5
    body_radius_m: PositiveFloat = 0.50  # the cylinder under the pad (paper, section III-C)


class HealthSpec(StrictModel):
    """How the ground station judges its drones and the tag stream (mission.health)."""

    # A drone unseen by motion capture this long is flown blind: it is landed and retired.
    mocap_stale_s: PositiveFloat = 0.3
    # A gap between two ground-station ticks longer than this is the ground station's own stall
    # (a frozen process): it counts as this long only when judging silence (mission.awake_clock).
    max_tick_gap_s: PositiveFloat = 0.1
    # A drone's radio silent this long is given up: its own firmware decides what it does
    # (a stock Crazyflie's commander watchdog levels out after 0.5 s without setpoints and
    # stops the motors after 2 s, commander.c).
    link_failsafe_s: PositiveFloat = 1.0
    # A drone given up that motion capture still sees is watched, not modelled: the others
    # avoid it where it is, and it is down once it has rested (slower than resting_speed_mps
    # for blind_settle_s) within resting_height_m of the floor or the pad's surface.
    resting_speed_mps: PositiveFloat = 0.1
    resting_height_m: PositiveFloat = 0.05
    # Motion-capture jump gate: no drone here flies faster than this (m/s) or accelerates by
    # more than this (m/s^2: a Crazyflie's thrust margin (T/W - 1) g; its tilt limit allows
    # 3.6 m/s^2 sideways). A sample outside both, plus the margin, is another body or a glitch.
    max_plausible_speed_mps: PositiveFloat = 4.0
    max_plausible_accel_mps2: PositiveFloat = 8.0
    jump_margin_m: NonNegativeFloat = 0.03
    velocity_smoothing: Annotated[float, Field(gt=0, le=1)] = 0.5  # new sample's weight
    # The declared noise of the lab's motion capture (m, 1 sigma): with noise, a pose repeated
    # bit for bit for frozen_frames frames is a frozen stream; without (a noiseless test
    # world), only a repeat while the drone is told to be frozen_setpoint_gap_m elsewhere is.
    mocap_position_noise_m: NonNegativeFloat = 0.0005  # Vicon Vantage: sub-millimetre
    frozen_frames: int = Field(10, ge=2)  # 0.1 s at 100 Hz
    frozen_setpoint_gap_m: PositiveFloat = 0.05
    # A blind landing: descent rate, the wait after it before the motors are cut, and the
    # speed of a move out of the robot's disc first.
    blind_descent_mps: PositiveFloat = 0.3
    blind_settle_s: NonNegativeFloat = 1.5
    blind_move_mps: PositiveFloat = 0.5
    # A drone landing blind touches down this far clear of the robot's disc.
    blind_keep_out_margin_m: NonNegativeFloat = 0.25
    moving_platform_mps: NonNegativeFloat = 0.05  # a pad estimated faster than this is moving
    blind_pass_margin_s: NonNegativeFloat = 0.3  # after the robot's predicted passage
    blind_max_wait_s: NonNegativeFloat = 8.0  # longest hover for the robot to pass
    # Tag plausibility gate: the platform's declared top speed and yaw rate (PlatformPrior)
    # plus these margins for the tag's pose noise at 4 m.
    platform_gate_speed_margin_mps: NonNegativeFloat = 0.5
    platform_gate_margin_m: NonNegativeFloat = 0.25
    platform_gate_yaw_rad: NonNegativeFloat = 0.5
    platform_gate_reset: int = Field(8, ge=1)  # rejections in a row: the track was wrong


class GroundStationSections(StrictModel):
    """The sections of a scenario that a ground station is configured with (shared by
    `GroundStationConfig` and `Scenario`)."""

    name: str = "paper"
    vehicles: dict[str, VehicleType]
    drones: list[DroneSpec]
    pad: PadSpec = PadSpec()
    tag: TagSpec = TagSpec()
    camera: CameraSpec = CameraSpec()
    planner: PlannerSpec = PlannerSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    mission: MissionSpec = MissionSpec()
    methods: dict[str, MethodSpec] = Field(default_factory=default_methods)
    platform: PlatformPrior = PlatformPrior()
    health: HealthSpec = HealthSpec()

    @model_validator(mode="after")
    def _one_leader_and_known_vehicles(self) -> GroundStationSections:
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
    def _search_within_the_planner(self) -> GroundStationSections:
        # The planner caps every drone's speed: a spiral flown faster leaves the drones behind
        # their goals, cutting its turns short.
        speed, cap = self.mission.search_speed_mps, self.planner.max_velocity_mps
        if speed > cap:
            raise ValueError(f"mission.search_speed_mps: {speed:g} m/s is faster than "
                             f"planner.max_velocity_mps ({cap:g} m/s)")
        return self

    @model_validator(mode="after")
    def _tag_in_sight(self) -> GroundStationSections:
        # The camera must resolve the tag where the swarm lands on it (the leader's camera is
        # about 0.5-1 m from the tag over the pad): at 1 m its black square spans at least
        # MIN_TAG_PX pixels, 2 per cell of its 8; and a lost tag is lost for longer than the
        # camera takes between two frames.
        camera = self.camera
        focal_px = min(camera.focal_px)
        tag_px = self.tag.size_m * focal_px / TAG_RESOLVE_RANGE_M
        if tag_px < MIN_TAG_PX:
            raise ValueError(f"camera: the tag spans {tag_px:.1f} px at "
                             f"{TAG_RESOLVE_RANGE_M:g} m, under the {MIN_TAG_PX} px AprilTag "
                             "needs (more pixels, a narrower field of view or a larger "
                             "tag.size_m)")
        frame_s = 1.0 / camera.fps
        if frame_s >= self.mission.tag_lost_timeout_s:
            raise ValueError(f"camera.fps: a frame every {frame_s:.3g} s, not sooner than "
                             f"mission.tag_lost_timeout_s ({self.mission.tag_lost_timeout_s:g}"
                             " s): the tag is lost between any two frames")
        return self

    @property
    def leader_index(self) -> int:
        return next(i for i, d in enumerate(self.drones) if d.role == "leader")

    @property
    def body_radii_m(self) -> list[float]:
        return [self.vehicles[d.vehicle].body_radius_m for d in self.drones]


class GroundStationConfig(GroundStationSections):
    """Everything the ground station is built from, and nothing of the world it flies in.

    `Scenario.ground_station` cuts it out of a scenario; a lab builds it from the same file.
    A `Scenario` is not a `GroundStationConfig`: a ground station cannot be handed the world."""
