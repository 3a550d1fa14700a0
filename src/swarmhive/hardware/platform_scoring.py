"""Scoring a lab flight against the tracked robot: landing errors in the platform frame.

The swarm file's `platform:` names the robot's rigid body (hardware.swarm_file.PlatformBody).
`PlatformScorer` owns a motion-capture stream of its own, of the drones' bodies and the robot's
(a second client of the same system), so the pad and the drones come from the same frames.
The backend, and so the ground station, keeps its own stream of the drones' bodies only: the
robot's pose never reaches an `Observations`, whether or not the platform is declared.

The scorer is the flight loop's `GroundTruth` (mission.runner.fly(truth=...)) and one of its
sinks (it drains its stream every tick). What the simulator's world reports, measured:

- `touchdown_xy`: each drone's position in the platform frame (the pad centre on its surface,
  x along the robot's forward), the median over the last `SCORE_WINDOW_S` of frames, read
  once the flight ends and, when every drone's motors are off, after `settle_s` more: where
  the drone came to rest on the pad, as the simulator's touchdown point (it rides with the
  pad from touchdown on);
- landed on the pad: at rest on the pad (within its radius less its edge margin, at the pad
  surface's height within mission.on_pad_height_tolerance_m, still over the window);
- separations and collisions from the same frames (mission.runner.MocapWatch);
- crashed: never said (motion capture alone cannot tell a crash from a drone set down
  beside the pad; such a drone is not landed, which fails the trial all the same).

The landing errors then follow in `FlightResult.record` exactly as in simulation, and
`record_fields` adds the success rule's verdict (experiments.metrics.trial_succeeded), the
landing RMSE and the robot's measured speed, for the operator to check the declared one.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config.ground_station import PadSpec
from swarmhive.geometry import yaw_of
from swarmhive.hardware.mocap import PoseSource
from swarmhive.hardware.swarm_file import PlatformBody
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import MocapFrame, Observations, SwarmCommand
from swarmhive.mission.runner import MocapWatch, TruthSnapshot

SETTLE_S = 0.5  # s after the flight, every motor off, before the touchdown points are read
SCORE_WINDOW_S = 0.3  # s of frames whose median is a drone's resting point
AT_REST_SPREAD_M = 0.03  # at rest: moved less than this over the window, relative to the pad
SPEED_STEP_S = 0.5  # s between the track's samples for the robot's speed (noise: mm / step)
AIRBORNE_M = 0.1  # above its floor by more than this and not on the pad: still flying


class PlatformScorer:
    """Scores flights on the swarm whose drone bodies are `poses`' first `n_drones` bodies
    and whose last body is the robot's (`body`). `floor_z` (N,) m: each drone's floor (its
    start height). `poses` must stamp frames on the backend's clock (bind_clock)."""

    def __init__(self, poses: PoseSource, body: PlatformBody, n_drones: int, pad: PadSpec,
                 on_pad_tolerance_m: float, floor_z: np.ndarray, settle_s: float = SETTLE_S):
        self.poses, self.body, self.n = poses, body, n_drones
        self.pad, self.on_pad_tolerance_m = pad, on_pad_tolerance_m
        self.floor_z = np.asarray(floor_z, dtype=float)
        self.settle_s = settle_s
        self.begin()

    # --- one flight --------------------------------------------------------------------------
    def begin(self) -> None:
        """A new flight: what the stream queued since the last one is dropped."""
        self.poses.poll()
        self._gs: GroundStation | None = None
        self._watch: MocapWatch | None = None
        self._t: list[float] = []
        self._drones: list[np.ndarray] = []  # (N, 3) each
        self._drones_valid: list[np.ndarray] = []
        self._pad: list[np.ndarray] = []  # (3,) pad centre, world frame
        self._pad_yaw: list[float] = []
        self._pad_valid: list[bool] = []

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        if self._gs is None:
            self._gs = gs
            self._watch = MocapWatch(gs.radii)
        self._take(command)

    def _take(self, command: SwarmCommand | None = None) -> None:
        frames = self.poses.poll()
        if not frames:
            return
        n = self.n
        drone_frames = []
        for frame in frames:
            self._t.append(frame.t_capture)
            self._drones.append(frame.positions[:n].copy())
            self._drones_valid.append(frame.valid[:n].copy())
            centre, yaw = self.pad_pose(frame.positions[n], frame.quaternions[n])
            self._pad.append(centre)
            self._pad_yaw.append(yaw)
            self._pad_valid.append(bool(frame.valid[n]))
            drone_frames.append(MocapFrame(frame.t_capture, frame.positions[:n],
                                           frame.quaternions[:n], frame.valid[:n]))
        if self._watch is not None and self._gs is not None and command is not None:
            self._watch(self._gs, Observations(frames[-1].t_capture, drone_frames), command)

    def pad_pose(self, position: np.ndarray, quaternion: np.ndarray) -> tuple[np.ndarray, float]:
        """The pad centre (3,) m, world frame, and the platform's yaw (rad) from the robot
        body's pose (quaternion x, y, z, w)."""
        offset = np.asarray(self.body.pad_offset_m, dtype=float)
        if not np.all(np.isfinite(quaternion)) or np.linalg.norm(quaternion) < 0.5:
            return np.full(3, np.nan), float("nan")
        centre = np.asarray(position, dtype=float) + Rotation.from_quat(quaternion).apply(offset)
        return centre, float(yaw_of(quaternion)) + self.body.yaw_offset_rad

    # --- GroundTruth ---------------------------------------------------------------------------
    def truth(self) -> TruthSnapshot:
        gs = self._gs
        if gs is not None and bool(gs.cut.all()):
            settle_by = time.monotonic() + self.settle_s
            while time.monotonic() < settle_by:
                time.sleep(0.02)
                self._take()
        else:
            self._take()
        n = self.n
        nothing = np.full(n, np.nan)
        watch = self._watch
        separation = (watch.min_clearance if watch is not None
                      and np.isfinite(watch.min_clearance) else 1e9)
        collisions = 0 if watch is None else watch.collisions
        if not self._t:
            false = np.zeros(n, dtype=bool)
            return TruthSnapshot(false, false, false.copy(), np.full((n, 2), np.nan), nothing,
                                 separation, collisions)
        xy, z, spread, last_z = self._resting_points()
        radius = self.pad.radius_m - self.pad.edge_margin_m
        on_pad = (np.isfinite(xy).all(axis=1) & (np.hypot(xy[:, 0], xy[:, 1]) <= radius)
                  & (np.abs(z) < self.on_pad_tolerance_m) & (spread < AT_REST_SPREAD_M))
        cut = gs.cut.copy() if gs is not None else np.zeros(n, dtype=bool)
        airborne = (np.isfinite(last_z) & (last_z > self.floor_z + AIRBORNE_M) & ~on_pad)
        return TruthSnapshot(on_pad, np.zeros(n, dtype=bool), airborne & ~cut, xy,
                             self._touchdown_times(on_pad), separation, collisions)

    def _resting_points(self):
        """Per drone over the last SCORE_WINDOW_S: median platform-frame xy (N, 2) and height
        above the pad surface (N,), the largest excursion from them (N,), and the newest valid
        world z (N,); NaN where a drone (or the pad) was not seen."""
        t = np.asarray(self._t)
        drones, valid = np.asarray(self._drones), np.asarray(self._drones_valid)
        pad, yaw = np.asarray(self._pad), np.asarray(self._pad_yaw)
        window = (t >= t[-1] - SCORE_WINDOW_S) & np.asarray(self._pad_valid)
        n = self.n
        xy, z = np.full((n, 2), np.nan), np.full(n, np.nan)
        spread, last_z = np.full(n, np.inf), np.full(n, np.nan)
        c, s = np.cos(yaw), np.sin(yaw)
        for i in range(n):
            seen = np.flatnonzero(valid[:, i])
            if seen.size:
                last_z[i] = drones[seen[-1], i, 2]
            rows = window & valid[:, i]
            if not rows.any():
                continue
            rel = drones[rows, i] - pad[rows]
            local = np.column_stack([c[rows] * rel[:, 0] + s[rows] * rel[:, 1],
                                     -s[rows] * rel[:, 0] + c[rows] * rel[:, 1], rel[:, 2]])
            median = np.median(local, axis=0)
            xy[i], z[i] = median[:2], median[2]
            spread[i] = float(np.max(np.linalg.norm(local - median, axis=1)))
        return xy, z, spread, last_z

    def _touchdown_times(self, on_pad: np.ndarray) -> np.ndarray:
        """(N,) s from the mission's start: when the ground station cut each drone's motors
        (the end of the record for a drone at rest on the pad it never cut)."""
        gs = self._gs
        times = np.full(self.n, np.nan)
        if gs is None or gs.t_start is None:
            return times
        for i, t_cut in gs.log.cut_times.items():
            times[i] = t_cut - gs.t_start
        fallback = self._t[-1] - gs.t_start
        return np.where(on_pad & ~np.isfinite(times), fallback, times)

    # --- the record ---------------------------------------------------------------------------
    def measured_speed_mps(self) -> float | None:
        """The pad centre's mean horizontal speed (m/s) from the mission's start to its last
        touchdown (or the end of the record): its track sampled every SPEED_STEP_S, so the
        motion capture's noise adds millimetres per step, not per frame. None on too short a
        track."""
        gs = self._gs
        t = np.asarray(self._t)
        valid = np.asarray(self._pad_valid, dtype=bool)
        if gs is None or gs.t_start is None or valid.sum() < 2:
            return None
        end = max(gs.log.cut_times.values()) if gs.log.cut_times else t[-1]
        t, pad = t[valid], np.asarray(self._pad)[valid]
        grid = np.arange(max(gs.t_start, t[0]), min(end, t[-1]) + 1e-9, SPEED_STEP_S)
        if grid.size < 3:
            return None
        track = np.column_stack([np.interp(grid, t, pad[:, k]) for k in (0, 1)])
        path = float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1)))
        return path / float(grid[-1] - grid[0])

    def record_fields(self, record: dict) -> dict:
        """What a scored lab trial adds to trial.json: the success rule's verdict, the RMSE of
        the landing errors (m, null when none) and the robot as motion capture saw it."""
        from swarmhive.experiments.metrics import trial_succeeded

        errors = [d["landing_error_m"] for d in record["drones"]
                  if d["landing_error_m"] is not None]
        speed = self.measured_speed_mps()
        return {
            "success": trial_succeeded(record),
            "landing_rmse_m": (float(np.sqrt(np.mean(np.square(errors)))) if errors else None),
            "platform_tracked": {
                "rigid_body": self.body.rigid_body,
                "frames": int(np.sum(self._pad_valid)),
                "measured_speed_mps": None if speed is None else round(speed, 4),
            },
        }

    def close(self) -> None:
        self.poses.close()
