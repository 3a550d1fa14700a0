"""The simulator as a ground-station backend, with the leader's vision in the loop.

`SimBackend` implements `mission.interface.Backend`. Between two ground-station ticks it steps
the world, and at the camera's frame rate it does what the leader's Raspberry Pi does: render
the frame the camera sees, run the tracker (AprilTag 3 + optical flow) on it, and send the
result to the ground station after the Pi's processing time and the link's delay. A Pi still
busy with the previous frame skips the new one, as the real one does. Setpoints reach the drones
after the command link's delay.

Faults (`scenario.faults`, sim.faults) enter at each of these points. A drone whose radio link
is down keeps its last setpoint, and its firmware's watchdog does with it what
`scenario.firmware` says (sim.onboard: a stock Crazyflie levels out after 0.5 s and stops its
motors after 2 s; the named option `hold_and_land` holds and lands it in place).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

import numpy as np

from swarmhive.config import Scenario
from swarmhive.mission.interface import Mode, Observations, SwarmCommand, TagDetection
from swarmhive.mission.runner import TruthSnapshot
from swarmhive.sim.contact import DroneStatus
from swarmhive.sim.faults import FaultInjector
from swarmhive.sim.onboard import LinkWatchdog
from swarmhive.sim.render import FrameRenderer, LeaderState
from swarmhive.sim.world import World
from swarmhive.vision import Camera, FlowMotionBound, LeaderTracker, PiLatencyModel, TagDetector
from swarmhive.vision.tracker import TrackResult

FrameSink = Callable[[float, np.ndarray], None]
# (capture time s, the tracker's result or None, the region searched or None: whole frame)
TrackSink = Callable[[float, TrackResult | None, tuple[int, int, int, int] | None], None]
TIME_EPS = 1e-9  # s, as World.step_to


class SimBackend:
    """The simulated world behind the Backend interface. Reproducible from `seed`."""

    def __init__(self, scenario: Scenario, seed: int, start_positions: np.ndarray,
                 start_yaws: np.ndarray, frame_sink: FrameSink | None = None,
                 track_sink: TrackSink | None = None):
        self.scenario = scenario
        streams = np.random.SeedSequence(seed).spawn(5)
        world_rng, render_rng, latency_rng, fault_rng, link_rng = (
            np.random.default_rng(s) for s in streams)
        self.world = World(scenario, world_rng, start_positions, start_yaws)
        self.drone_names = [d.name for d in scenario.drones]
        self.leader = scenario.leader_index
        self.renderer = FrameRenderer(scenario)
        camera = Camera.from_spec(scenario.camera)
        detector = TagDetector.from_scenario(camera, scenario)
        self.tracker = LeaderTracker(camera, detector, scenario.vision,
                                     motion_bound=FlowMotionBound.from_sections(scenario))
        self.latency = PiLatencyModel(scenario.vision.latency, latency_rng)
        self.faults = FaultInjector(scenario.faults, fault_rng, len(self.drone_names),
                                    self.leader)
        self._render_rng = render_rng
        self._link_rng = link_rng
        self._frame_period = 1.0 / scenario.camera.fps
        self._next_frame_t = 0.0
        self._pi_busy_until = -np.inf
        self._detections: list[tuple[float, int, TagDetection]] = []  # heap by arrival time
        self._commands: list[tuple[float, int, SwarmCommand]] = []  # heap by delivery time
        self._sequence = 0
        self._held: list[np.ndarray] | None = None
        self.frame_sink = frame_sink
        self.track_sink = track_sink
        self.frames_rendered = 0
        self.frames_detected = 0
        self._last_reached = np.zeros(len(self.drone_names))  # last setpoint received, s
        self.watchdog = LinkWatchdog(scenario.firmware, len(self.drone_names))
        self._tag_points = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]],
                                    float) * (scenario.tag.size_m / 2)

    def now(self) -> float:
        return self.world.t

    def send(self, command: SwarmCommand) -> None:
        link = self.scenario.link
        if link.command_drop_prob > 0 and self._link_rng.random() < link.command_drop_prob:
            return
        self._sequence += 1
        heapq.heappush(self._commands,
                       (self.world.t + link.command_latency_s, self._sequence, command))

    def advance(self, until_t: float) -> Observations:
        # One tolerance for every time comparison, the world's own: step_to(t) returns once the
        # clock is within TIME_EPS of t, so the loop must call that "reached" too.
        while self.world.t < until_t - TIME_EPS:
            next_command = self._commands[0][0] if self._commands else np.inf
            self.world.step_to(min(until_t, self._next_frame_t, next_command))
            while self._commands and self._commands[0][0] <= self.world.t + TIME_EPS:
                self._apply(heapq.heappop(self._commands)[2])
            if self._next_frame_t <= self.world.t + TIME_EPS:
                self._camera_frame(self._next_frame_t)
                self._next_frame_t += self._frame_period
        detections = []
        while self._detections and self._detections[0][0] <= until_t + TIME_EPS:
            detections.append(heapq.heappop(self._detections)[2])
        mocap = self.faults.filter_mocap(self.world.pop_mocap())
        link_ok = self.faults.link_ok(self.world.t)
        self._vehicle_faults(link_ok)
        return Observations(self.world.t, mocap, detections, link_ok)

    def _vehicle_faults(self, link_ok: np.ndarray) -> None:
        world = self.world
        gust = self.faults.gust(world.t, world.positions[:, 2] - self.scenario.pad.height_m)
        if gust is not None:
            world.set_wind(np.asarray(self.scenario.wind.mean_mps, float) + gust)
        self._last_reached[link_ok] = world.t
        if self._held is None:
            return
        # The link-lost drones' own firmware (sim.onboard): it overwrites the setpoint it holds.
        silent_s = np.where(link_ok, 0.0, world.t - self._last_reached)
        resting = world.status != DroneStatus.FLYING
        if self.watchdog.apply(world.t, silent_s, self._held, resting):
            world.set_setpoints(*self._held)

    def _apply(self, command: SwarmCommand) -> None:
        # A drone whose radio link is down keeps the last setpoint it received.
        reachable = self.faults.link_ok(self.world.t) & ~self.watchdog.acting
        self.watchdog.heard(reachable)  # a fresh setpoint ends the watchdog's hold
        if self._held is not None and not reachable.all():
            lost = ~reachable
            fields = [np.array(a, copy=True) for a in (command.modes, command.positions,
                      command.velocities, command.accelerations, command.yaws)]
            for new, old in zip(fields, self._held, strict=True):
                new[lost] = old[lost]
        else:
            fields = [np.array(a, copy=True) for a in (command.modes, command.positions,
                      command.velocities, command.accelerations, command.yaws)]
        self._held = fields
        self.world.set_setpoints(*fields)

    def _camera_frame(self, t_capture: float) -> None:
        ready_t = t_capture + self.latency.readout_s  # the frame reaches the Pi's memory
        if ready_t < self._pi_busy_until or self.faults.drop_frame(t_capture):
            return  # the Pi is still computing on an earlier frame: this one is skipped
        world = self.world
        platform = world.platform_state()
        i = self.leader
        leader = LeaderState(world.positions[i], world.quaternions[i], world.velocities[i],
                             world.body_rates[i])
        image = self.renderer.render(leader, platform, self._render_rng)
        image = self.faults.corrupt_frame(t_capture, image, lambda: self._tag_pixels(platform))
        self.frames_rendered += 1
        if self.frame_sink is not None:
            self.frame_sink(t_capture, image)
        tracking = self.tracker.tracking  # the mode this frame is processed in
        result = self.tracker.process(image, t_capture)
        if self.track_sink is not None:
            self.track_sink(t_capture, result, self.tracker.last_roi)
        compute_s = self.latency.sample_compute(tracking) + self.faults.latency_spike()
        self._pi_busy_until = ready_t + compute_s
        if result is None:
            return
        self.frames_detected += 1
        arrival = ready_t + compute_s + self.latency.sample_link()
        detection = TagDetection.from_track(result, arrival)
        for delivered in self.faults.leader_stream(detection):
            self._sequence += 1
            heapq.heappush(self._detections, (delivered.t_arrival, self._sequence, delivered))

    def _tag_pixels(self, platform) -> np.ndarray | None:
        """The tag's corners (4, 2) in the leader's image, or None when behind the camera."""
        i = self.leader
        corners = self.renderer.tag_corners_cam(self.world.positions[i], self.world.quaternions[i],
                                                platform.position, platform.yaw,
                                                self._tag_points)
        if np.any(corners[:, 2] < 0.05):
            return None
        return self.renderer.camera.project(corners)

    def truth(self) -> TruthSnapshot:
        """What the world knows and no ground station sees (mission.runner.GroundTruth)."""
        world = self.world
        status = np.asarray(world.status)
        return TruthSnapshot(
            landed_on_pad=status == DroneStatus.LANDED_PAD,
            crashed=status == DroneStatus.CRASHED, flying=status == DroneStatus.FLYING,
            touchdown_xy=world.touchdown_xy.copy(), touchdown_time_s=world.touchdown_time.copy(),
            min_separation_m=float(world.min_separation_m), collisions=len(world.collisions))

    def close(self) -> None:
        n = len(self.drone_names)
        self.world.set_setpoints(np.full(n, Mode.CUT), self.world.positions.copy(),
                                 np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n))
