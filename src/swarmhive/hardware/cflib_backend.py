"""The lab as a `mission.interface.Backend`: Crazyflies over cflib, motion capture, the camera.

    backend = CflibBackend(load_swarm_file("crazyflies.yaml"),
                           MotionCaptureSource.from_spec("vicon:10.0.0.5", bodies, clock=...),
                           DetectionReceiver("tcp://leader-pi:5556"))
    backend.prepare()            # reset and wait for every estimator (mocap must be streaming)
    ... ground-station loop: backend.send(cmd); obs = backend.advance(t + dt) ...
    backend.end_flight()         # lands whoever is airborne, stops motors; links stay open
    backend.fly_to_start()       # optional: the swarm flies back to its initial positions
    backend.prepare()            # ... and the next trial on the same links
    backend.close()              # lands whoever is airborne, then cuts motors, releases all

A pump thread (every `pump_period_s`) forwards each motion-capture pose to its drone
(extpose), keeps the frames for `advance`, runs the safety watchdogs and carries out a safety
landing or cut even when the ground-station loop is stuck. While the safety state is not
NOMINAL the ground station's commands are ignored. When every drone is down (landed and
stopped, or cut, or unreachable with its firmware watchdog stopping it) `advance` raises
`SafetyStop`, which the caller reports as an aborted flight. Each `prepare()` begins a flight:
a fresh safety monitor, each drone's safety-landing height where motion capture sees it rest,
its battery minimum and link drops counted from then (`flight_stats`).
The backend's clock is `time.monotonic()` less its start time.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from swarmhive.hardware.link import CrazyflieLink, LinkError
from swarmhive.hardware.mocap import PoseSource
from swarmhive.hardware.safety import SafetyLimits, SafetyMonitor, SafetyState
from swarmhive.hardware.swarm_file import SwarmFile
from swarmhive.mission.interface import (
    BackendStop,
    MocapFrame,
    Mode,
    Observations,
    SwarmCommand,
)

if TYPE_CHECKING:
    from swarmhive.hardware.camera_node import DetectionReceiver

logger = logging.getLogger(__name__)


_CEILING_MARGIN_M = 0.1  # fly_to_start's highest layer stays this far under the fence's top


def transit_heights(lowest_m: float, n: int, layer_m: float, ceiling_m: float) -> np.ndarray:
    """(n,) m: the heights `fly_to_start` flies each drone back at, `layer_m` apart from
    `lowest_m` up, the layers squeezed (never under `lowest_m`) to stay below `ceiling_m`."""
    if n > 1 and lowest_m + layer_m * (n - 1) > ceiling_m:
        layer_m = max(0.0, ceiling_m - lowest_m) / (n - 1)
    return lowest_m + layer_m * np.arange(n)


class SafetyStop(BackendStop):
    """Every drone is down after a safety landing or cut; `reason` says what triggered it."""


class CflibBackend:
    """Fly the swarm in `swarm` with poses from `poses` and the leader's `detections`.

    `limits` default to the swarm file's `safety:` section."""

    def __init__(self, swarm: SwarmFile, poses: PoseSource | None,
                 detections: DetectionReceiver | None = None,
                 limits: SafetyLimits | None = None, *, use_extpose: bool = True,
                 pump_period_s: float = 0.01, connect_timeout_s: float = 15.0,
                 rw_cache: str | None = None, install_sigint: bool = True,
                 t0_monotonic: float | None = None):
        import cflib.crtp

        cflib.crtp.init_drivers()
        self.swarm = swarm
        self.drone_names = swarm.names
        self.t0 = time.monotonic() if t0_monotonic is None else t0_monotonic
        self.poses, self.detections = poses, detections
        for source in (poses, detections):  # stamp arrivals on this backend's clock
            if source is not None and hasattr(source, "bind_clock"):
                source.bind_clock(self.now)
        limits = limits or swarm.safety
        self.limits, self.use_extpose = limits, use_extpose
        self.pump_period_s = pump_period_s
        self.safety = SafetyMonitor(limits, len(swarm.drones),
                                    watch_detections=detections is not None)
        self.links = [CrazyflieLink(d, self.now, rw_cache) for d in swarm.drones]
        self.starts = np.array([d.initial_position for d in swarm.drones], dtype=float)
        self.ground_z = self.starts[:, 2].copy()  # where a safety landing lands: see prepare
        self._frames: deque[MocapFrame] = deque(maxlen=5000)
        self._last_pose: MocapFrame | None = None
        self._last_sent_pose_t = -np.inf  # capture time of the last pose sent as extpose
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._safety_done = False
        self.pump_error: BaseException | None = None
        self._connect_all(connect_timeout_s)
        self._pump = threading.Thread(target=self._pump_loop, name="cflib-pump", daemon=True)
        self._pump.start()
        self._previous_sigint = None
        if install_sigint and threading.current_thread() is threading.main_thread():
            self._previous_sigint = signal.signal(signal.SIGINT, self._on_sigint)

    # --- setup ----------------------------------------------------------------------------------
    def _connect_all(self, timeout_s: float) -> None:
        """Open every link in parallel; one line naming each drone that failed."""
        pool = ThreadPoolExecutor(max_workers=len(self.links), thread_name_prefix="cf-connect")
        futures = [pool.submit(link.open) for link in self.links]
        deadline = time.monotonic() + timeout_s
        errors = []
        for link, future in zip(self.links, futures, strict=True):
            try:
                future.result(timeout=max(0.0, deadline - time.monotonic()))
            except LinkError as err:
                errors.append(str(err))
            except TimeoutError:
                errors.append(f"{link.entry.name} ({link.entry.uri}): no answer in {timeout_s} s")
        pool.shutdown(wait=False)
        if errors:
            for link in self.links:
                link.close()
            raise LinkError("; ".join(errors))

    def prepare(self, timeout_s: float = 10.0) -> None:
        """Begin a flight: reset every onboard estimator, wait until all have converged on the
        mocap poses, and take each drone's resting height (motion capture) as the height a
        safety landing lands it back to (the floor, or the pad it landed on last trial)."""
        for link in self.links:
            link.reset_estimator()
        deadline = time.monotonic() + timeout_s
        while not all(link.estimator_converged() for link in self.links):
            if time.monotonic() > deadline:
                names = [k.entry.name for k in self.links if not k.estimator_converged()]
                raise LinkError(f"estimator did not converge in {timeout_s} s on "
                                f"{', '.join(names)} (is motion capture reaching them?)")
            time.sleep(0.05)
        self._new_flight()
        resting = self.resting_positions()
        self.ground_z = np.where(np.isfinite(resting[:, 2]), resting[:, 2], self.starts[:, 2])

    def _new_flight(self) -> None:
        with self._lock:
            self.safety = SafetyMonitor(self.limits, len(self.links),
                                        watch_detections=self.detections is not None)
            self._safety_done = False
            self._frames.clear()
        for link in self.links:
            link.new_flight()

    def resting_positions(self) -> np.ndarray:
        """(N, 3) m: each drone's newest motion-capture position (nan where none yet)."""
        self._take_poses()
        with self._lock:
            pose = self._last_pose
        if pose is None:
            return np.full((len(self.links), 3), np.nan)
        return np.where(pose.valid[:, None], pose.positions, np.nan)

    def batteries(self) -> list[float]:
        """Each drone's pm.vbat as last logged (V, nan before any)."""
        return [link.vbat_v for link in self.links]

    def flight_stats(self) -> dict:
        """The flight so far, per drone: lowest pm.vbat (V, null before any log) and how many
        times its link went down."""
        with self._lock:
            drops = self.safety.link_drops.tolist()
        return {"battery_min_v": [None if not np.isfinite(k.vbat_min_v) else round(k.vbat_min_v, 3)
                                  for k in self.links],
                "link_drops": drops}

    def fly_to_start(self, height_m: float = 0.4, speed_mps: float = 0.5,
                     tolerance_m: float = 0.15, layer_m: float = 0.25) -> None:
        """Fly every drone from where it rests back to its swarm file's `initial_position`
        and land it there, with the onboard high-level commander: straight up to `height_m`
        above the highest of the rest and start points, each drone `layer_m` above the one
        before it (a robot that turned while they rode it leaves them mirrored, and their
        straight paths back would cross), level at `speed_mps`, down at the landing speed,
        motors stopped. What a lab does between two trials when nobody carries the swarm
        back. The safety watchdogs run throughout; one that fires lands the swarm where it is
        and raises SafetyStop. LinkError if a drone ends farther than `tolerance_m` from its
        start (or is not seen)."""
        resting = self.resting_positions()
        if not np.all(np.isfinite(resting)):
            raise LinkError("fly_to_start: not every drone is seen by motion capture")
        self._new_flight()
        if self.detections is not None:
            self.detections.poll()  # what queued since the last flight: its stamp is now's
        self.ground_z = self.starts[:, 2].copy()  # a safety landing on the way: to the floor
        with self._lock:
            self.safety.start_flight(self.now())
        transit_z = transit_heights(float(max(resting[:, 2].max(), self.starts[:, 2].max())
                                          + height_m), len(self.links), layer_m,
                                    self.limits.fence_max_m[2] - _CEILING_MARGIN_M)
        yaws = self._yaws()
        rise = max(1.0, float((transit_z - resting[:, 2]).max()) / speed_mps)
        for link, z, yaw in zip(self.links, transit_z, yaws, strict=True):
            link.takeoff(float(z), rise, float(yaw))
        self._fly_for(rise + 0.3)
        travel = max(1.0, float(np.linalg.norm(self.starts[:, :2] - resting[:, :2], axis=1)
                                .max()) / speed_mps)
        for link, start, z, yaw in zip(self.links, self.starts, transit_z, yaws, strict=True):
            link.go_to([start[0], start[1], float(z)], float(yaw), travel)
        self._fly_for(travel + 0.3)
        descent = max(1.0, float((transit_z - self.starts[:, 2]).max())
                      / self.limits.land_speed_mps)
        for link, start in zip(self.links, self.starts, strict=True):
            link.land(float(start[2]), descent)
        self._fly_for(descent + 0.5)
        with self._lock:
            for link in self.links:
                link.stop_motors()
        settle_by = time.monotonic() + 1.0  # motors off a few mm up: it drops onto its feet
        while time.monotonic() < settle_by:
            landed = self.resting_positions()
            if np.all(np.abs(landed[:, 2] - self.starts[:, 2]) < self.limits.landed_height_m):
                break
            time.sleep(0.05)
        off = np.linalg.norm(landed[:, :2] - self.starts[:, :2], axis=1)
        far = [f"{k.entry.name} ({d:.2f} m)" for k, d in zip(self.links, off, strict=True)
               if not d <= tolerance_m]
        if far:
            raise LinkError(f"fly_to_start: not back at the start: {', '.join(far)}")

    def _yaws(self) -> np.ndarray:
        """(N,) rad: each drone's yaw in the newest motion-capture frame (0 where unseen)."""
        with self._lock:
            pose = self._last_pose
        if pose is None:
            return np.zeros(len(self.links))
        x, y, z, w = pose.quaternions.T
        yaws = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return np.where(pose.valid, yaws, 0.0)

    def _fly_for(self, seconds: float) -> None:
        """Wait while the onboard commanders fly; a safety landing or cut ends it (SafetyStop
        once every drone is down)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if self.detections is not None:
                self.detections.poll()  # no mission to hand them to: kept alive, dropped
            if self.safety.state != SafetyState.NOMINAL:
                land_by = time.monotonic() + 3.0 / max(self.limits.land_speed_mps, 0.1) + 2.0
                while not self._safety_done and time.monotonic() < land_by:
                    time.sleep(0.02)
                raise SafetyStop(self.safety.reason)
            time.sleep(0.02)

    def takeoff(self, height_m: float, duration_s: float) -> None:
        """Arm and take every drone off with the onboard high-level commander (for tests and
        a first hover; the mission usually takes off with streamed setpoints)."""
        self.safety.start_flight(self.now())
        for link, ground in zip(self.links, self.ground_z, strict=True):
            link.takeoff(ground + height_m, duration_s)

    # --- the Backend interface ------------------------------------------------------------------
    def now(self) -> float:
        return time.monotonic() - self.t0

    def advance(self, until_t: float) -> Observations:
        while self.now() < until_t:
            time.sleep(min(0.005, max(0.0, until_t - self.now())))
        self._take_poses()
        with self._lock:
            frames = list(self._frames)
            self._frames.clear()
        detections = self.detections.poll() if self.detections is not None else []
        t = self.now()
        if self._safety_done:
            raise SafetyStop(self.safety.reason)
        critical = np.array([link.battery_critical(t, self.limits.battery_critical_hold_s)
                             for link in self.links])
        return Observations(t, frames, [d for d in detections if d.t_arrival <= t],
                            self.link_ok(t), critical)

    def send(self, command: SwarmCommand) -> None:
        t = self.now()
        with self._lock:
            if self.safety.state != SafetyState.NOMINAL:
                return  # the safety landing or cut owns the drones now
            command = self.safety.filter_command(t, command)
            if self.safety.state != SafetyState.NOMINAL:
                return
            if np.any(command.modes != Mode.IDLE) and not self.safety.flying:
                self.safety.start_flight(t)
            for i, link in enumerate(self.links):
                mode = int(command.modes[i])
                if mode == Mode.FULL_STATE:
                    link.arm()
                    link.send_full_state(command.positions[i], command.velocities[i],
                                         command.accelerations[i], float(command.yaws[i]))
                elif mode == Mode.POSITION:
                    link.arm()
                    link.send_position(command.positions[i], float(command.yaws[i]))
                elif mode == Mode.CUT:
                    # The ground station's touchdown cut: motors off with the stop setpoint, the
                    # drone left flyable. The supervisor's emergency stop (which locks it until
                    # a power cycle) is kept for the safety cut (Ctrl-C twice).
                    if not link.motors_off:
                        link.stop_motors()
                elif not link.motors_off:  # IDLE after flight: motors off (touchdown)
                    link.stop_motors()

    def link_ok(self, t: float | None = None) -> np.ndarray:
        t = self.now() if t is None else t
        return np.array([k.link_ok(t, self.limits.link_timeout_s) for k in self.links])

    def end_flight(self, reason: str = "flight ended") -> None:
        """Land whoever is airborne (bounded by the landing time) and stop every motor; the
        links stay open for the next `prepare()`."""
        with self._lock:
            airborne = any(not link.motors_off for link in self.links)
            if self.safety.state == SafetyState.NOMINAL and airborne:
                self.safety._trigger(self.now(), SafetyState.LANDING, reason)
        deadline = time.monotonic() + 3.0 / max(self.limits.land_speed_mps, 0.1) + 2.0
        while airborne and not self._safety_done and time.monotonic() < deadline:
            time.sleep(0.02)
        with self._lock:
            for link in self.links:
                link.stop_motors()

    def close(self) -> None:
        """Land whoever is airborne (bounded by the landing time), cut motors, release all."""
        self.end_flight("backend closed")
        self._stop.set()
        self._pump.join(timeout=1.0)
        for link in self.links:
            link.stop_motors()
        # cflib's close_link waits up to 1 s for its receive thread: close all at once
        closers = [threading.Thread(target=link.close, daemon=True) for link in self.links]
        for closer in closers:
            closer.start()
        for closer in closers:
            closer.join(timeout=3.0)
        for source in (self.poses, self.detections):  # their threads end with the flight
            if source is not None:
                source.close()
        if self._previous_sigint is not None:
            signal.signal(signal.SIGINT, self._previous_sigint)
            self._previous_sigint = None

    # --- safety ---------------------------------------------------------------------------------
    def interrupt(self) -> SafetyState:
        """What Ctrl-C does: the first lands every drone, the second cuts every motor."""
        with self._lock:
            state = self.safety.interrupt(self.now())
        if state == SafetyState.CUT:
            self._cut_all()  # at once, not at the next pump tick
        return state

    def _on_sigint(self, signum, frame) -> None:
        self.interrupt()

    def _cut_all(self) -> None:
        with self._lock:
            for link in self.links:
                link.emergency_stop()
            self._safety_done = True

    def _pump_loop(self) -> None:
        while not self._stop.wait(self.pump_period_s):
            try:
                self._pump_once()
            except Exception as err:  # keep the safety loop alive whatever one tick hit
                logger.exception("pump tick failed")
                self.pump_error = err

    def _take_poses(self) -> None:
        """Drain the pose source into the mission's queue. Both the pump and the flight loop
        do: a loop whose process starves the pump thread of the interpreter still sees every
        frame that arrived, rather than a motion-capture outage that never happened."""
        if self.poses is None:
            return
        with self._lock:  # poll and queue as one: two drainers must not reorder frames
            frames = self.poses.poll()
            if frames:
                self._frames.extend(frames)
                self._last_pose = frames[-1]
                self.safety.mocap_arrived(frames[-1].t_capture)

    def _pump_once(self) -> None:
        t = self.now()
        self._take_poses()
        with self._lock:
            newest = self._last_pose
            if newest is not None and newest.t_capture > self._last_sent_pose_t:
                self._last_sent_pose_t = newest.t_capture
            else:
                newest = None  # already sent (or none yet)
            if self.detections is not None and self.detections.last_message_t is not None:
                self.safety.detection_arrived(self.detections.last_message_t)
            self.safety.links(t, self.link_ok(t))
        if newest is not None:  # the newest pose is what the estimator needs
            for i in np.flatnonzero(newest.valid):
                quaternion = newest.quaternions[i] if self.use_extpose else None
                self.links[i].send_pose(newest.positions[i], quaternion)
        with self._lock:
            positions = self._last_pose.positions if self._last_pose is not None else None
            state = self.safety.check(t, positions)
            if state == SafetyState.LANDING:
                self._run_landing(t)
            elif state == SafetyState.CUT and not self._safety_done:
                self._cut_all()

    def _run_landing(self, t: float) -> None:
        down = []
        for i, link in enumerate(self.links):
            if not link.link_ok(t, self.limits.link_timeout_s):
                down.append(True)  # unreachable: its firmware watchdog stops its motors
            elif link.motors_off:
                down.append(True)
            elif link.landing_until is None:
                link.begin_landing(t, float(self.ground_z[i]), self.limits.land_speed_mps)
                down.append(False)
            elif t >= link.landing_until:
                link.stop_motors()
                down.append(True)
            else:
                down.append(False)
        if all(down):
            self._safety_done = True
