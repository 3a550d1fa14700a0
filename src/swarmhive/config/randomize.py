"""Randomized scenarios (issue 13): a scenario's `randomize:` section, the bands of the world it
draws from, and the draw of one trial's concrete world from the trial's seed.

A band is `[low, high]` (low <= high) in the unit its name says; each value is drawn uniformly
within it. A section left out is not drawn (the scenario's own values stand). Only world
sections are drawn (config/world.py): a ground station's configuration is never randomized, so
a controller is tested on a world it does not read.

`draw_world(scenario, seed)` returns the concrete scenario of that trial (no `randomize:` left)
and the drawn sections as a document fragment: written into trial.json as `drawn`, a file of
`base: <the scenario>` plus that fragment re-flies the trial alone.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, StrictInt, model_validator

from swarmhive.config.base import FiniteFloat, Probability, StrictModel, check_range
from swarmhive.config.world import MAX_WAYPOINT_TURN_RAD
from swarmhive.geometry import fillet_tangent_lengths

Band = tuple[FiniteFloat, FiniteFloat]
PathKind = Literal["line", "arc", "circle", "s_curve", "stop_and_go", "waypoints"]
ALL_PATH_KINDS: tuple[PathKind, ...] = ("line", "arc", "circle", "s_curve", "stop_and_go",
                                        "waypoints")

# The draw's stream: entropy (seed, tag), apart from the simulator's and the start's streams
# (children of the bare seed, sim.backend) and the fault profiles' (tag 9), so the draw and
# the flight share no variates.
DRAW_ENTROPY_TAG = 13


def check_band(name: str, band: tuple[float, float], low: float | None, high: float | None,
               unit: str = "") -> None:
    """One-line errors of a band: each end within [low, high], and its low end not above its
    high end."""
    for end in band:
        check_range(name, end, low, high, unit)
    check_range(name, band[1], low=band[0], unit=unit, why="a band is [low, high]")


class _Bands(StrictModel):
    """A section of bands: `_LIMITS` gives each band's allowed range and unit."""

    _LIMITS: dict[str, tuple[float | None, float | None, str]] = {}

    @model_validator(mode="after")
    def _bands(self) -> _Bands:
        for name, (low, high, unit) in self._LIMITS.items():
            check_band(name, getattr(self, name), low, high, unit)
        return self


class RobotBands(_Bands):
    """The robot's path (sim.robot): its kind, drawn uniformly from `kinds`, and its figures."""

    kinds: list[PathKind] = Field(default_factory=lambda: list(ALL_PATH_KINDS), min_length=1)
    speed_mps: Band = (0.0, 2.0)
    accel_mps2: Band = (0.3, 2.5)  # the drive's acceleration and brake
    radius_m: Band = (1.0, 6.0)  # arc and circle
    arc_angle_rad: Band = (0.5, 3.1)
    s_curve_amplitude_m: Band = (0.3, 1.5)
    s_curve_wavelength_m: Band = (4.0, 12.0)
    stop_period_s: Band = (1.0, 6.0)  # stop-and-go: drive, then stand, each this long
    start_delay_s: Band = (0.0, 3.0)
    # A robot that stops for good: with this probability it brakes at its acceleration
    # limit at a time drawn from `stop_at_s` and stands still (faults.robot_brake_at_s).
    stop_for_good_prob: Probability = 0.1
    stop_at_s: Band = (2.0, 15.0)
    # A waypoints route: this many legs (a whole number drawn within the band), each this
    # long, turning left or right by this much at each corner, with fillets of radius_m.
    leg_count: tuple[StrictInt, StrictInt] = (2, 5)
    leg_m: Band = (2.0, 8.0)
    turn_rad: Band = (0.3, 2.0)
    heading_rad: Band = (-math.pi, math.pi)  # the robot's heading at t=0

    # A turn tighter than 1 m, at 2 m/s, is 2 rad/s of yaw: beyond a differential drive
    # carrying a pad.
    _LIMITS = {"speed_mps": (0.0, 10.0, "m/s"), "accel_mps2": (0.05, 10.0, "m/s^2"),
               "radius_m": (1.0, None, "m"), "arc_angle_rad": (0.01, 2 * math.pi, "rad"),
               "s_curve_amplitude_m": (0.01, None, "m"),
               "s_curve_wavelength_m": (0.5, None, "m"),
               "stop_period_s": (0.1, None, "s"), "start_delay_s": (0.0, None, "s"),
               "stop_at_s": (0.0, None, "s"), "leg_count": (1, 50, "legs"),
               "leg_m": (0.5, None, "m"), "turn_rad": (0.0, MAX_WAYPOINT_TURN_RAD, "rad"),
               "heading_rad": (-math.pi, math.pi, "rad")}

    @model_validator(mode="after")
    def _distinct_kinds(self) -> RobotBands:
        if len(set(self.kinds)) != len(self.kinds):
            raise ValueError("kinds: each path kind at most once")
        return self

    @model_validator(mode="after")
    def _s_curves_bend_no_tighter_than_radius(self) -> RobotBands:
        # The S-curve's amplitude is drawn no larger than its wavelength allows (see
        # s_curve_amplitude_cap_m): at the shortest wavelength the band's lowest amplitude must
        # still be allowed, or some draws would have no amplitude to take.
        shortest, lowest = self.s_curve_wavelength_m[0], self.s_curve_amplitude_m[0]
        cap = s_curve_amplitude_cap_m(shortest, self.radius_m[0])
        if lowest > cap:
            raise ValueError(
                f"s_curve_amplitude_m: {lowest:g} m at the {shortest:g} m wavelength bends "
                f"tighter than radius_m's {self.radius_m[0]:g} m (at most {cap:.3g} m there)")
        return self


def s_curve_amplitude_cap_m(wavelength_m: float, radius_m: float) -> float:
    """The largest amplitude of y = A sin(2 pi x / wavelength) whose tightest bend (at its
    crests, radius wavelength^2 / (4 pi^2 A)) is `radius_m`."""
    return wavelength_m ** 2 / (4.0 * math.pi ** 2 * radius_m)


class StartBands(_Bands):
    """The swarm's start (experiments.trial.start_positions): its distance from the robot and
    its bearing from the robot's heading (pi: behind, +-pi/2: beside, 0: ahead)."""

    distance_m: Band = (1.0, 5.0)
    bearing_rad: Band = (-math.pi, math.pi)

    # Closer than 1 m, a drone resting beside the robot is under its pad's rim.
    _LIMITS = {"distance_m": (1.0, 50.0, "m"), "bearing_rad": (-math.pi, math.pi, "rad")}


class WindBands(_Bands):
    """The mean wind, from a direction drawn uniformly, and its Dryden gusts (sim.wind)."""

    mean_mps: Band = (0.0, 4.0)  # horizontal speed
    gust_intensity_mps: Band = (0.0, 1.5)

    _LIMITS = {"mean_mps": (0.0, 20.0, "m/s"), "gust_intensity_mps": (0.0, 10.0, "m/s")}


class MocapBands(_Bands):
    """Motion-capture noise and latency (sim.mocap)."""

    position_noise_m: Band = (0.0002, 0.003)
    attitude_noise_rad: Band = (0.0005, 0.01)
    latency_s: Band = (0.002, 0.03)

    # Later than the ground station's 0.3 s staleness gate (HealthSpec), every frame is stale.
    _LIMITS = {"position_noise_m": (0.0, 0.1, "m"), "attitude_noise_rad": (0.0, 0.5, "rad"),
               "latency_s": (0.0, 0.25, "s")}


class LinkBands(_Bands):
    """The radio links (sim.link): command drops and latency to the drones, and the
    leader-to-ground latency of detections (vision.latency)."""

    command_drop_prob: Band = (0.0, 0.05)
    command_latency_s: Band = (0.002, 0.03)
    detection_link_mean_s: Band = (0.002, 0.03)

    _LIMITS = {"command_drop_prob": (0.0, 0.5, ""), "command_latency_s": (0.0, 0.25, "s"),
               "detection_link_mean_s": (0.0, 0.25, "s")}


class CameraSensorBands(_Bands):
    """The leader's camera sensor (sim.render): noise and defocus of each frame."""

    noise_std: Band = (0.5, 6.0)  # grey levels (0-255)
    defocus_sigma_px: Band = (0.0, 0.8)

    _LIMITS = {"noise_std": (0.0, 50.0, "grey levels"), "defocus_sigma_px": (0.0, 5.0, "px")}


class RandomizeSpec(StrictModel):
    """A scenario's `randomize:` section: the world sections drawn per trial, each within its
    bands. A section left out (null) is not drawn."""

    robot: RobotBands | None = None
    start: StartBands | None = None
    wind: WindBands | None = None
    mocap: MocapBands | None = None
    link: LinkBands | None = None
    camera_sensor: CameraSensorBands | None = None


def _uniform(rng: np.random.Generator, band: tuple[float, float]) -> float:
    return float(rng.uniform(band[0], band[1]))


def _draw_robot(bands: RobotBands, rng: np.random.Generator, document: dict) -> dict:
    # Every figure is drawn whatever the kind, so a section's draws never depend on another's.
    kind = bands.kinds[int(rng.integers(len(bands.kinds)))]
    radius = _uniform(rng, bands.radius_m)
    speed, accel = _uniform(rng, bands.speed_mps), _uniform(rng, bands.accel_mps2)
    arc_angle = _uniform(rng, bands.arc_angle_rad)
    # An S-curve bends no tighter than an arc may (radius_m's low end): its amplitude is drawn
    # within the band up to what the drawn wavelength allows. Same variates in the same order
    # as every other figure, so a draw the cap does not touch is the uncapped draw exactly.
    amplitude_share, wavelength = float(rng.uniform()), _uniform(rng, bands.s_curve_wavelength_m)
    low, high = bands.s_curve_amplitude_m
    high = min(high, s_curve_amplitude_cap_m(wavelength, bands.radius_m[0]))
    path: dict[str, Any] = {
        "kind": kind, "speed_mps": speed, "accel_mps2": accel, "radius_m": radius,
        "arc_angle_rad": arc_angle, "s_curve_amplitude_m": low + (high - low) * amplitude_share,
        "s_curve_wavelength_m": wavelength,
        "stop_period_s": _uniform(rng, bands.stop_period_s),
        "start_delay_s": _uniform(rng, bands.start_delay_s)}
    stops = rng.uniform() < bands.stop_for_good_prob
    stop_at = _uniform(rng, bands.stop_at_s)
    brake_at = stop_at if stops else document["faults"]["robot_brake_at_s"]
    path["waypoints_m"] = _draw_route(bands, rng, radius)
    heading = _uniform(rng, bands.heading_rad)
    return {"robot": {"path": path, "heading_rad": heading},
            "faults": {"robot_brake_at_s": brake_at}}


def _draw_route(bands: RobotBands, rng: np.random.Generator, radius_m: float) -> list:
    """A waypoints route from the origin along +x: legs of drawn length turning left or
    right, each leg lengthened where needed to hold the fillets at both its ends."""
    legs = int(rng.integers(bands.leg_count[0], bands.leg_count[1] + 1))
    lengths = rng.uniform(bands.leg_m[0], bands.leg_m[1], legs)
    turns = rng.uniform(bands.turn_rad[0], bands.turn_rad[1], legs - 1) * rng.choice(
        [-1.0, 1.0], legs - 1)
    tangents = np.concatenate([[0.0], fillet_tangent_lengths(turns, radius_m), [0.0]])
    lengths = np.maximum(lengths, tangents[:-1] + tangents[1:] + 0.1)
    headings = np.concatenate([[0.0], np.cumsum(turns)])
    steps = lengths[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])
    points = np.cumsum(steps, axis=0)
    points[0, 1] = 0.0  # exactly on +x
    return [[float(x), float(y)] for x, y in points]


def _draw_start(bands: StartBands, rng: np.random.Generator, document: dict) -> dict:
    distance = _uniform(rng, bands.distance_m)
    return {"start": {"distance_behind_m": [distance, distance],
                      "bearing_rad": _uniform(rng, bands.bearing_rad)}}


def _draw_wind(bands: WindBands, rng: np.random.Generator, document: dict) -> dict:
    speed, direction = _uniform(rng, bands.mean_mps), float(rng.uniform(-math.pi, math.pi))
    mean = [speed * math.cos(direction), speed * math.sin(direction), 0.0]
    return {"wind": {"mean_mps": mean,
                     "gust_intensity_mps": _uniform(rng, bands.gust_intensity_mps)}}


def _draw_mocap(bands: MocapBands, rng: np.random.Generator, document: dict) -> dict:
    return {"mocap": {"position_noise_m": _uniform(rng, bands.position_noise_m),
                      "attitude_noise_rad": _uniform(rng, bands.attitude_noise_rad),
                      "latency_s": _uniform(rng, bands.latency_s)}}


def _draw_link(bands: LinkBands, rng: np.random.Generator, document: dict) -> dict:
    return {"link": {"command_drop_prob": _uniform(rng, bands.command_drop_prob),
                     "command_latency_s": _uniform(rng, bands.command_latency_s)},
            "vision": {"latency": {"link_mean_s": _uniform(rng, bands.detection_link_mean_s)}}}


def _draw_camera_sensor(bands: CameraSensorBands, rng: np.random.Generator,
                        document: dict) -> dict:
    return {"camera_sensor": {"noise_std": _uniform(rng, bands.noise_std),
                              "defocus_sigma_px": _uniform(rng, bands.defocus_sigma_px)}}


# In a fixed order, each section on its own stream (its position here).
_DRAWS: tuple[tuple[str, Any], ...] = (
    ("robot", _draw_robot), ("start", _draw_start), ("wind", _draw_wind),
    ("mocap", _draw_mocap), ("link", _draw_link), ("camera_sensor", _draw_camera_sensor))


def draw_fragment(randomize: RandomizeSpec, seed: int, document: dict) -> dict:
    """The drawn sections of the trial of `seed` (a document fragment, `randomize: null` in
    it), from the scenario `document` (model_dump, python mode) they replace values of."""
    from swarmhive.config.loading import merge

    root = np.random.SeedSequence([int(seed), DRAW_ENTROPY_TAG])
    streams = root.spawn(len(_DRAWS))
    fragment: dict = {}
    for (section, draw), stream in zip(_DRAWS, streams, strict=True):
        bands = getattr(randomize, section)
        if bands is not None:
            fragment = merge(fragment, draw(bands, np.random.default_rng(stream), document))
    fragment["randomize"] = None
    return fragment
