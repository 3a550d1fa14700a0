"""The swarm's health as the ground station sees it: which drones can still be flown, and the
safe end of those that cannot.

Three gates, each on what reaches the ground station only:

- Motion capture plausibility (`screen`): a sample that moved farther from the drone's last
  accepted pose than any drone can fly in the time between them (a swapped rigid body, a jump)
  is marked invalid; so is a pose repeated bit for bit for `frozen_frames` frames (a frozen
  stream re-sent as new: a real system's noise never repeats a pose) while the drone is told to
  be elsewhere (with a declared noiseless mocap, more than `frozen_setpoint_gap_m` away).
- Staleness, links and batteries (`update`): a drone whose last valid pose is older than
  `mocap_stale_s`, whose radio link has been down for `link_failsafe_s`, or whose battery the
  backend reports flat, is retired for good; so is a drone whose
  pose failed the plausibility gate (after a swap, the time-scaled bound would soon accept the
  other body's track: once mocap has lied about a drone, its identity is not trusted again).
- Tag plausibility (`PlatformGate`): a platform measurement that jumps farther, or turns more,
  than the robot can in the time since the last accepted one is rejected (false detections).

A retired drone leaves the mission (the phase machine treats it as cut) but stays an obstacle at
its last known position. It is landed blind (`override`): where it was last seen (well over
the pad: `pad_safe_m` from its centre, it lands there; moving out would cross its neighbours),
or, when that is over the robot's rim or beside it, first moved radially out of the robot's
disc (`keep_out_m` from the pad's last estimate) at its height; then a setpoint descending
at `blind_descent_mps`, and its motors are cut once that descent has had time to reach the
floor. The mission is not over while a drone that is not retired cannot hear its commands (a
cut sent during a short link loss).
A drone whose link is lost cannot hear any of this: its own firmware decides what it does (a
stock Crazyflie levels out, coasts and stops its motors after 2 s; other firmware may land it).
While motion capture still sees it, nothing about that firmware is assumed: the others avoid
it where it is tracked, and it is down once it has rested on the floor or the pad's surface.
Unseen, the blind-landing model above stands in for it. A drone retired over a moving pad
hovers until the robot has passed (predicted from the pad's estimate), then descends: landing
in place, it came down on the rim of a pad sliding away.

Every threshold is a field of `config.HealthSpec`, in the ground station's configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swarmhive.config import HealthSpec, PlatformPrior
from swarmhive.geometry import wrap_angle
from swarmhive.mission.awake_clock import AwakeClock
from swarmhive.mission.interface import MocapFrame, Mode, SwarmCommand

# Up to this many drones `screen` works on plain floats (ten: the swarm10 scenario).
SMALL_SCREEN = 10


@dataclass
class Retirement:
    t: float
    reason: str
    position: np.ndarray  # (3,) its last setpoint (or last known pose), world frame
    spot: np.ndarray  # (2,) where it lands, world frame
    move_s: float = 0.0  # time to reach the spot at its height, before descending


@dataclass
class SwarmHealth:
    """Health of N drones, judged with the thresholds of `spec`."""

    n: int
    spec: HealthSpec
    keep_out_m: float = 0.0  # radius around the pad's centre where no drone lands blind
    pad_safe_m: float = 0.0  # ... except within this of the centre: over the pad, it lands there
    surfaces_z: tuple[float, ...] = ()  # heights (m) a drone can rest on besides its floor
    retired: np.ndarray = field(init=False)
    retirements: dict[int, Retirement] = field(init=False, default_factory=dict)
    mocap_rejected: int = 0

    def __post_init__(self):
        self.retired = np.zeros(self.n, dtype=bool)
        self._accepted_p = np.full((self.n, 3), np.nan)
        self._accepted_t = np.full(self.n, -np.inf)
        self._accepted_v = np.zeros((self.n, 3))
        self._repeats = np.zeros(self.n, dtype=int)
        self._link_lost_since = np.full(self.n, np.nan)
        self._setpoints: np.ndarray | None = None
        self._jumped = np.zeros(self.n, dtype=bool)
        self.unreachable = np.zeros(self.n, dtype=bool)
        self._frozen = np.zeros(self.n, dtype=bool)
        self._awake = AwakeClock(self.spec.max_tick_gap_s)
        self._last_seen = np.full(self.n, -np.inf)
        self._resting_since = np.full(self.n, np.nan)  # slower than resting_speed_mps since

    # --- gates ------------------------------------------------------------------------------

    def screen(self, frame: MocapFrame, flown: np.ndarray | None = None) -> MocapFrame:
        """The frame with implausible samples (jumps, frozen poses) marked invalid. `flown`
        (N,) bool: the drones still flown (motors on); only their samples must follow their
        velocity (a touchdown's slide on the pad moves a cut drone a few cm at once)."""
        if self.n <= SMALL_SCREEN:
            return self._screen_floats(frame, flown)
        return self._screen_arrays(frame, flown)

    def _screen_arrays(self, frame: MocapFrame, flown: np.ndarray | None) -> MocapFrame:
        """screen, vectorised over the swarm."""
        valid = frame.valid.copy()
        p = frame.positions
        dt = frame.t_capture - self._accepted_t
        seen = np.isfinite(self._accepted_p[:, 0])
        last = np.where(seen[:, None], self._accepted_p, p)
        jump = np.linalg.norm(p - last, axis=1)
        spec = self.spec
        jumped = seen & (jump > spec.max_plausible_speed_mps * dt + spec.jump_margin_m)
        span = np.where(np.isfinite(dt), dt, 0.0)
        # Horizontal only: touching down stops a drone's fall within a sample, legitimately.
        course = (p - (last + self._accepted_v * span[:, None]))[:, :2]
        off_course = np.sqrt(np.einsum("nk,nk->n", course, course))
        steered = np.ones(self.n, bool) if flown is None else np.asarray(flown, bool)
        jumped |= seen & steered & (
            off_course > 0.5 * spec.max_plausible_accel_mps2 * span**2 + spec.jump_margin_m)
        same = seen & np.all(p == self._accepted_p, axis=1)
        self._repeats = np.where(valid & same, self._repeats + 1, 0)
        frozen = self._repeats >= spec.frozen_frames
        if self._setpoints is not None:
            # A point that has converged onto its setpoint exactly (a noiseless test world)
            # repeats too; a frozen stream is never exactly where the drone is told to be.
            gap = 1e-6 if spec.mocap_position_noise_m > 0 else spec.frozen_setpoint_gap_m
            frozen &= np.linalg.norm(self._setpoints - p, axis=1) > gap
        else:
            frozen[:] = False
        bad = valid & (jumped | frozen)
        self._jumped |= valid & jumped
        self._frozen |= valid & frozen
        self.mocap_rejected += int(bad.sum())
        valid &= ~bad
        moved = valid & seen & (span > 0)
        if moved.any():
            sample_v = (p[moved] - self._accepted_p[moved]) / span[moved, None]
            self._accepted_v[moved] += spec.velocity_smoothing * (
                sample_v - self._accepted_v[moved])
        self._accepted_p[valid] = p[valid]
        self._accepted_t[valid] = frame.t_capture
        if not bad.any():
            return frame
        return MocapFrame(frame.t_capture, frame.positions, frame.quaternions, valid)

    def _screen_floats(self, frame: MocapFrame, flown: np.ndarray | None) -> MocapFrame:
        """_screen_arrays drone by drone on plain floats, for the few drones where numpy's
        cost per call is most of the work: the same operations in the same order (norms
        summed as numpy's row reductions sum them), so the same numbers and states."""
        spec = self.spec
        t = frame.t_capture
        positions = np.asarray(frame.positions, dtype=float).tolist()
        valid = np.asarray(frame.valid, dtype=bool).tolist()
        accepted_p = self._accepted_p.tolist()
        accepted_t = self._accepted_t.tolist()
        accepted_v = self._accepted_v.tolist()
        repeats = self._repeats.tolist()
        steered = [True] * self.n if flown is None else np.asarray(flown, bool).tolist()
        setpoints = None if self._setpoints is None else self._setpoints.tolist()
        gap = 1e-6 if spec.mocap_position_noise_m > 0 else spec.frozen_setpoint_gap_m
        jump_limit_speed, margin = spec.max_plausible_speed_mps, spec.jump_margin_m
        half_accel = 0.5 * spec.max_plausible_accel_mps2
        rejected = 0
        frozen_frames, smoothing = spec.frozen_frames, spec.velocity_smoothing
        for i, p in enumerate(positions):
            dt = t - accepted_t[i]
            a = accepted_p[i]
            seen = math.isfinite(a[0])
            (px, py, pz), (lx, ly, lz) = p, (a if seen else p)
            dx, dy, dz = px - lx, py - ly, pz - lz
            jump = math.sqrt(dx * dx + dy * dy + dz * dz)
            jumped = seen and jump > jump_limit_speed * dt + margin
            span = dt if math.isfinite(dt) else 0.0
            vx, vy, vz = accepted_v[i]
            c0, c1 = px - (lx + vx * span), py - (ly + vy * span)
            off_course = math.sqrt(c0 * c0 + c1 * c1)
            jumped = jumped or (seen and steered[i]
                                and off_course > half_accel * (span * span) + margin)
            same = seen and px == a[0] and py == a[1] and pz == a[2]
            repeats[i] = repeats[i] + 1 if valid[i] and same else 0
            frozen = repeats[i] >= frozen_frames
            if setpoints is None:
                frozen = False
            elif frozen:
                sx, sy, sz = (setpoints[i][0] - px, setpoints[i][1] - py,
                              setpoints[i][2] - pz)
                frozen = math.sqrt(sx * sx + sy * sy + sz * sz) > gap
            bad = valid[i] and (jumped or frozen)
            if valid[i] and jumped:
                self._jumped[i] = True
            if valid[i] and frozen:
                self._frozen[i] = True
            if bad:
                rejected += 1
                valid[i] = False
            if valid[i] and seen and span > 0:
                accepted_v[i] = [vx + smoothing * ((px - a[0]) / span - vx),
                                 vy + smoothing * ((py - a[1]) / span - vy),
                                 vz + smoothing * ((pz - a[2]) / span - vz)]
            if valid[i]:
                accepted_p[i], accepted_t[i] = p, t
        self._repeats = np.array(repeats, dtype=self._repeats.dtype)
        self._accepted_p = np.array(accepted_p, dtype=float).reshape(self.n, 3)
        self._accepted_t = np.array(accepted_t, dtype=float)
        self._accepted_v = np.array(accepted_v, dtype=float).reshape(self.n, 3)
        self.mocap_rejected += rejected
        if not rejected:
            return frame
        return MocapFrame(frame.t_capture, frame.positions, frame.quaternions,
                          np.array(valid, dtype=bool))

    def update(self, t: float, last_seen: np.ndarray, positions: np.ndarray,
               link_ok: np.ndarray | None, watch: np.ndarray,
               platform_xy: np.ndarray | None = None,
               platform_velocity_xy: np.ndarray | None = None,
               battery_critical: np.ndarray | None = None) -> list[int]:
        """Retire watched drones whose pose is stale or implausible, whose link is lost or
        whose battery is flat (`battery_critical` (N,) bool, None: not known); returns the
        newly retired indices. `last_seen` (N,) capture times, `positions` (N, 3)
        last known, `platform_xy` (2,) the pad's last estimated centre (None: unknown) and
        `platform_velocity_xy` (2,) m/s its estimated velocity (None: static)."""
        if link_ok is None:
            link_ok = np.ones(self.n, dtype=bool)
        lost = ~np.asarray(link_ok, bool)
        self.unreachable = lost
        seen_rows = np.asarray(last_seen, dtype=float).tolist() if self.n <= SMALL_SCREEN else None
        if seen_rows is not None and not any(map(math.isnan, seen_rows)):
            candidates = self._update_floats(t, seen_rows, lost)
        else:
            candidates = self._update_arrays(t, last_seen, lost)
        flat = (np.zeros(self.n, dtype=bool) if battery_critical is None
                else np.asarray(battery_critical, bool))
        stale, silent = candidates
        newly = watch & ~self.retired & (stale | silent | self._jumped | self._frozen | flat)
        if not newly.any():  # the usual tick: nobody retires
            return []
        spec = self.spec
        for i in np.flatnonzero(newly):
            reason = ("motion capture jump" if self._jumped[i] else
                      "motion capture frozen" if self._frozen[i] else
                      "motion capture stale" if stale[i] else
                      "radio link lost" if silent[i] else "battery critical")
            # Where it was told to be, not where mocap last put it: the drone is tracking that
            # setpoint, and a frozen or swapped pose may be off by the planner's lead.
            last = positions[i] if self._setpoints is None else self._setpoints[i]
            spot = last[:2].copy()
            # A deaf drone's own failsafe lands it straight down from the setpoint it holds
            # (sim.backend): the others must avoid it there, not where we would move it.
            moving = (platform_velocity_xy is not None
                      and float(np.hypot(*platform_velocity_xy)) > spec.moving_platform_mps)
            wait_s = 0.0
            if platform_xy is not None and platform_velocity_xy is not None and moving:
                # A moving pad slides out from under a drone landing blind in place (it came
                # down on the rim and tipped over): it hovers where it is until the robot's
                # disc, carried on at the estimated velocity, has passed, then descends.
                wait_s = self._robot_passed_s(platform_xy - spot, platform_velocity_xy)
            elif platform_xy is not None and not reason == "radio link lost":
                away = spot - platform_xy
                distance = float(np.hypot(*away))
                if self.pad_safe_m <= distance < self.keep_out_m:
                    direction = away / distance if distance > 1e-6 else np.array([-1.0, 0.0])
                    spot = platform_xy + direction * self.keep_out_m
            move_s = float(np.hypot(*(spot - last[:2]))) / spec.blind_move_mps + wait_s
            self.retirements[int(i)] = Retirement(t, reason, last.copy(), spot, move_s)
        self.retired |= newly
        return [int(i) for i in np.flatnonzero(newly)]

    def _update_arrays(self, t: float, last_seen: np.ndarray,
                       lost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """update's clocks (link losses, rests, sightings), vectorised over the swarm; returns
        (stale (N,), silent (N,))."""
        self._link_lost_since = np.where(lost, np.where(np.isnan(self._link_lost_since), t,
                                                        self._link_lost_since), np.nan)
        spec = self.spec
        self._awake.tick(t)
        resting = np.linalg.norm(self._accepted_v, axis=1) < spec.resting_speed_mps
        self._resting_since = np.where(resting, np.where(np.isnan(self._resting_since), t,
                                                         self._resting_since), np.nan)
        self._last_seen = np.maximum(self._last_seen, last_seen)
        # Unseen for mocap_stale_s of the ground station's own awake time: a stall of its own
        # process (the frames may be waiting to be read) does not retire the swarm.
        stale = ((t - last_seen > spec.mocap_stale_s)
                 & (self._awake.silence(t, last_seen) > spec.mocap_stale_s))
        silent = lost & (t - self._link_lost_since >= spec.link_failsafe_s)
        return stale, silent

    def _update_floats(self, t: float, seen_rows: list[float],
                       lost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """_update_arrays drone by drone on plain floats (`seen_rows`, the capture times as
        floats, without NaN: numpy's maximum keeps a NaN, max may not), the same operations,
        so the same states."""
        spec = self.spec
        self._awake.tick(t)
        lost_rows = lost.tolist()
        lost_since, resting_since = self._link_lost_since.tolist(), self._resting_since.tolist()
        previous_seen = self._last_seen.tolist()
        stale, silent = [], []
        for i, (v0, v1, v2) in enumerate(self._accepted_v.tolist()):
            if lost_rows[i]:
                lost_since[i] = t if math.isnan(lost_since[i]) else lost_since[i]
            else:
                lost_since[i] = math.nan
            if math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) < spec.resting_speed_mps:
                resting_since[i] = t if math.isnan(resting_since[i]) else resting_since[i]
            else:
                resting_since[i] = math.nan
            seen = seen_rows[i]
            previous_seen[i] = max(previous_seen[i], seen)
            stale.append(t - seen > spec.mocap_stale_s
                         and self._awake.silence(t, seen) > spec.mocap_stale_s)
            silent.append(lost_rows[i] and t - lost_since[i] >= spec.link_failsafe_s)
        self._link_lost_since = np.array(lost_since, dtype=float)
        self._resting_since = np.array(resting_since, dtype=float)
        self._last_seen = np.array(previous_seen, dtype=float)
        return np.array(stale, dtype=bool), np.array(silent, dtype=bool)

    def _robot_passed_s(self, offset: np.ndarray, velocity: np.ndarray) -> float:
        """Seconds until the disc of radius keep_out_m about the pad's centre, now `offset`
        (2,) m from the drone's spot and moving at `velocity` (2,) m/s, has left the spot for
        good (0 when it never covers it again), plus blind_pass_margin_s, at most
        blind_max_wait_s. Roots of |offset + velocity t| = keep_out_m."""
        a = float(velocity @ velocity)
        b = float(offset @ velocity)
        c = float(offset @ offset) - self.keep_out_m**2
        disc = b * b - a * c
        if disc < 0:
            return 0.0  # the disc misses the spot
        leaves = (-b + np.sqrt(disc)) / a
        if leaves <= 0:
            return 0.0  # already passed
        return float(min(leaves + self.spec.blind_pass_margin_s, self.spec.blind_max_wait_s))

    # --- the blind landing -------------------------------------------------------------------

    def _descent(self, i: int, t: float, floor_z: float) -> tuple[float, bool]:
        r = self.retirements[i]
        elapsed = max(0.0, t - r.t - r.move_s)
        rate = self.spec.blind_descent_mps
        z = max(floor_z - 0.05, r.position[2] - rate * elapsed)
        down = elapsed > (r.position[2] - floor_z) / rate + self.spec.blind_settle_s
        return z, down

    def _watched(self, i: int, t: float) -> bool:
        """Retired for its link only, and still seen by motion capture we trust."""
        return (self.retirements[i].reason == "radio link lost"
                and not (self._jumped[i] or self._frozen[i])
                and t - self._last_seen[i] <= self.spec.mocap_stale_s)

    def _rested(self, i: int, t: float, z: float, floor_z: float) -> bool:
        heights = np.array([floor_z, *self.surfaces_z])
        return (float(np.min(np.abs(z - heights))) <= self.spec.resting_height_m
                and t - self._resting_since[i] >= self.spec.blind_settle_s)

    def believed_positions(self, t: float, positions: np.ndarray) -> np.ndarray:
        """`positions` (N, 3) with each retired drone where its blind landing puts it now: the
        obstacle the others avoid (its mocap is lost, stale, frozen or another body's). A deaf
        drone motion capture still sees stays where it is seen."""
        if not self.retirements:
            return positions
        believed = positions.copy()
        for i, r in self.retirements.items():
            if self._watched(i, t):
                continue
            share = min(1.0, (t - r.t) / r.move_s) if r.move_s > 0 else 1.0
            believed[i, :2] = r.position[:2] + share * (r.spot - r.position[:2])
            believed[i, 2] = max(0.0, r.position[2]
                                 - self.spec.blind_descent_mps * max(0.0, t - r.t - r.move_s))
        return believed

    def untrusted_mocap(self, t: float) -> np.ndarray:
        """(N,) bool: the retired drones whose motion capture is not their motion (every
        retired one but those retired for their link alone and still seen, `_watched`)."""
        untrusted = np.zeros(self.n, dtype=bool)
        for i in self.retirements:
            untrusted[i] = not self._watched(i, t)
        return untrusted

    def believed_velocities(self, t: float, velocities: np.ndarray | None) -> np.ndarray | None:
        """`velocities` (N, 3) m/s, motion capture's, with each retired drone moving as
        believed_positions moves it: what its lost or untrusted motion capture reads is not its
        motion. A retired drone's mocap frozen at one spot while its history read 1.5 m/s kept
        the planner's braking cap pushing a landing drone 0.4 m away off its spot, again and
        again (never-raises fuzz). None (no measured velocities) stays None."""
        if velocities is None or not self.retirements:
            return velocities
        believed = np.array(velocities, dtype=float)
        for i, r in self.retirements.items():
            if self._watched(i, t):
                continue
            moving = r.move_s > 0 and t - r.t < r.move_s
            believed[i, :2] = (r.spot - r.position[:2]) / r.move_s if moving else 0.0
            descending = (not moving and r.position[2] - self.spec.blind_descent_mps
                          * max(0.0, t - r.t - r.move_s) > 0.0)
            believed[i, 2] = -self.spec.blind_descent_mps if descending else 0.0
        return believed

    def all_down(self, t: float, floor_z: np.ndarray, positions: np.ndarray) -> bool:
        """Every retired drone down and cut, and every other one within reach of its commands.
        `positions` (N, 3): where motion capture last saw each drone."""
        if (self.unreachable & ~self.retired).any():
            return False
        return all(self._rested(i, t, float(positions[i, 2]), float(floor_z[i]))
                   if self._watched(i, t) else self._descent(i, t, float(floor_z[i]))[1]
                   for i in self.retirements)

    def override(self, command: SwarmCommand, floor_z: np.ndarray) -> SwarmCommand:
        """The command with every retired drone landing blind in place, then cut."""
        self._setpoints = command.positions.copy()
        if not self.retirements:
            return command
        modes, positions = command.modes.copy(), command.positions.copy()
        velocities, accelerations = command.velocities.copy(), command.accelerations.copy()
        for i, r in self.retirements.items():
            z, down = self._descent(i, command.t, float(floor_z[i]))
            moving = command.t - r.t < r.move_s
            share = min(1.0, (command.t - r.t) / r.move_s) if r.move_s > 0 else 1.0
            xy = r.position[:2] + share * (r.spot - r.position[:2])
            modes[i] = Mode.CUT if down else Mode.FULL_STATE
            positions[i] = [xy[0], xy[1], z]
            velocities[i] = 0.0
            if moving:
                velocities[i, :2] = (r.spot - r.position[:2]) / r.move_s
            elif not down:
                velocities[i, 2] = -self.spec.blind_descent_mps
            accelerations[i] = 0.0
        self._setpoints = positions.copy()
        return SwarmCommand(command.t, modes, positions, velocities, accelerations,
                            command.yaws)


class PlatformGate:
    """Rejects platform measurements the robot cannot have produced since the last accepted one.

    The bounds are the declared platform's (`PlatformPrior`: top speed and yaw rate) with the
    margins of `HealthSpec`; never the simulated robot's."""

    def __init__(self, spec: HealthSpec, platform: PlatformPrior):
        self.spec = spec
        self.max_speed_mps = platform.max_speed_mps + spec.platform_gate_speed_margin_mps
        self.max_yaw_rate_rad_s = platform.max_yaw_rate_rad_s
        self._t: float | None = None
        self._position = np.zeros(3)
        self._yaw = 0.0
        self._rejections = 0
        self.rejected = 0

    def accept(self, t: float, position: np.ndarray, yaw: float) -> bool:
        spec = self.spec
        if self._t is not None and self._rejections < spec.platform_gate_reset:
            dt = abs(t - self._t)
            jump = float(np.linalg.norm(position - self._position))
            turn = abs(float(wrap_angle(yaw - self._yaw)))
            if (jump > self.max_speed_mps * dt + spec.platform_gate_margin_m
                    or turn > self.max_yaw_rate_rad_s * dt + spec.platform_gate_yaw_rad):
                self._rejections += 1
                self.rejected += 1
                return False
        self._t, self._position, self._yaw = t, np.asarray(position, float).copy(), float(yaw)
        self._rejections = 0
        return True
