"""The simulated world: the swarm, its onboard controllers, the robot, contact, wind, mocap.

`World.step_to(t)` advances the clock in fixed steps of 1 / `scenario.sim.rate_hz` (500 Hz
default): each step runs the onboard controllers (position loop at 100 Hz, attitude and rate
every step), integrates the rigid bodies (RK4), then resolves contact, drone-drone proximity
(at 100 Hz, enough at < 5 m/s closing speeds to catch any overlap of bodies >= 5 cm across) and
motion capture. Work that cannot matter is skipped: contact and ground effect are evaluated only
while some airborne drone is near a surface, and nothing is integrated while every drone rests
with its motors off.

Arrays are over drones in `scenario.drones` order. `positions`, `velocities`, `quaternions`,
`body_rates` and `rotor_speeds` are live views, updated in place: copy them to keep a snapshot.
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import Scenario
from swarmhive.geometry import quat_from_yaw, wrap_angle, yaw_of
from swarmhive.mission.interface import MocapFrame, Mode
from swarmhive.sim.contact import (
    MAX_PENETRATION_M,
    ROTOR_PLANE_ABOVE_FEET_M,
    DroneStatus,
    PairContacts,
    classify_touch,
    surface_heights,
)
from swarmhive.sim.controller import OnboardController
from swarmhive.sim.dynamics import POS, RigidBodies, VehicleArrays, ground_effect_factor
from swarmhive.sim.faults import TurningRobot, victim
from swarmhive.sim.high_level import HighLevelCommander, HighLevelKind
from swarmhive.sim.mocap import MocapSystem
from swarmhive.sim.robot import PlatformState, Robot
from swarmhive.sim.wind import WindField

__all__ = ["DroneStatus", "PlatformState", "World"]

PAIR_CHECK_HZ = 100.0
WIND_UPDATE_HZ = 100.0
GRAVITY = 9.81


class World:
    """N drones resting at `start_positions` (N, 3) m with `start_yaws` (N,) rad at t = 0."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator,
                 start_positions: np.ndarray, start_yaws: np.ndarray):
        self.scenario = scenario
        n = len(scenario.drones)
        self.n = n
        vehicles = [scenario.vehicles[d.vehicle] for d in scenario.drones]
        self.params = VehicleArrays.from_types(vehicles)
        self.dt = 1.0 / scenario.sim.rate_hz
        self.bodies = RigidBodies(self.params, self.dt)
        gains = [scenario.controller_for(d.vehicle) for d in scenario.drones]
        self.controller = OnboardController(self.params, gains, self.dt)
        self.commander = HighLevelCommander(n)
        faults = scenario.faults
        self.robot: Robot | TurningRobot = Robot(scenario.robot, scenario.pad,
                                                 faults.robot_brake_at_s)
        if faults.robot_turn_at_s is not None:
            self.robot = TurningRobot(self.robot, faults.robot_turn_at_s,
                                      faults.robot_turn_rate_rad_s)
        mocap_rng, wind_rng, self._touchdown_rng = rng.spawn(3)
        self.mocap = MocapSystem(scenario.mocap, n, mocap_rng)
        self.wind = WindField(scenario.wind, wind_rng)
        self.pairs = PairContacts(self.params.body_radius)
        b = self.bodies
        self.positions, self.velocities = b.positions, b.velocities
        self.quaternions, self.body_rates = b.quaternions, b.body_rates
        self.rotor_speeds = b.rotor_speeds
        self.positions[...] = np.asarray(start_positions, dtype=float).reshape(n, 3)
        self.quaternions[...] = quat_from_yaw(np.asarray(start_yaws, dtype=float).reshape(n))
        self.bodies.wind[...] = self.wind.velocity[:, None]
        # Fault: one drone's rotors give this share of their thrust (a worn motor); ground effect
        # multiplies on top of it.
        self.motor_factor = np.ones(n)
        weak = victim(faults.weak_motor_drone, n, scenario.leader_index)
        self.motor_factor[weak] = faults.weak_motor_factor
        self.bodies.thrust_factor[:] = self.motor_factor
        self.t = 0.0
        self._steps = 0
        self.status = np.full(n, int(DroneStatus.IDLE))
        self.touchdown_xy = np.full((n, 2), np.nan)
        self.touchdown_time = np.full(n, np.nan)
        self._rest_position = self.positions.copy()
        self._rest_quaternion = self.quaternions.copy()
        self._ride_xy = np.zeros((n, 2))  # platform frame, for drones on the pad
        self._ride_yaw = np.zeros(n)
        pad = scenario.pad
        self._pad_height, self._pad_radius = pad.height_m, pad.radius_m
        self._robot_radius = scenario.robot.body_radius_m
        self._crash_speed = scenario.sim.crash_speed_mps
        self._ground_effect = scenario.sim.ground_effect
        self._ge_max = scenario.sim.ground_effect_max
        # Above 8 rotor radii the Cheeseman-Bennett gain is < 0.1 %: not worth computing.
        self._near_margin = max(MAX_PENETRATION_M, 8.0 * float(self.params.rotor_radius.max())
                                if self._ground_effect else 0.0)
        self._ge_set = False
        self._hl_active = False
        self.bodies.wind_active = self.wind.active
        self._pair_every = max(1, int(round(scenario.sim.rate_hz / PAIR_CHECK_HZ)))
        self._wind_every = max(1, int(round(scenario.sim.rate_hz / WIND_UPDATE_HZ)))
        on_pad = self._over_pad_at_start()
        if on_pad.any():
            self._land_on_pad(on_pad, self.robot.state(0.0), record=False)
        self._refresh_sets()
        self.mocap.capture(0.0, self.positions, self.quaternions)

    # --- the lead's interface ---------------------------------------------------------------

    @property
    def collisions(self) -> list[tuple[float, int, int]]:
        return self.pairs.collisions

    @property
    def min_separation_m(self) -> float:
        return self.pairs.min_clearance_m

    def set_setpoints(self, modes: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                      accelerations: np.ndarray, yaws: np.ndarray) -> None:
        """Streamed setpoints (held until the next call); they override high-level trajectories,
        as low-level setpoints do in the firmware."""
        self.commander.active[:] = False
        self._hl_active = False
        self.controller.set_setpoints(modes, positions, velocities, accelerations, yaws)

    def high_level(self, i: int, kind: HighLevelKind, target: np.ndarray | None, yaw: float,
                   duration_s: float) -> None:
        """Crazyflie high-level command for drone i (see sim.high_level)."""
        c = self.controller
        if self.commander.active[i]:
            pos, _, _, yaws = self.commander.evaluate(self.t)
            start, start_yaw = pos[i], float(yaws[i])
        elif c.armed[i]:
            start, start_yaw = c.target_position[i].copy(), float(c.target_yaw[i])
        else:
            start, start_yaw = self.positions[i].copy(), float(yaw_of(self.quaternions[i]))
        self.commander.plan(i, self.t, kind, start, start_yaw, target, yaw, duration_s)
        modes = c.modes.copy()
        modes[i] = Mode.IDLE if kind == "stop" else Mode.FULL_STATE
        target_position = c.target_position.copy()
        target_position[i] = start
        yaws = c.target_yaw.copy()
        yaws[i] = start_yaw
        active = self.commander.active.copy()
        c.set_setpoints(modes, target_position, c.target_velocity.copy(),
                        c.target_acceleration.copy(), yaws)
        self.commander.active[:] = active
        self._hl_active = bool(active.any())
        self._apply_high_level()

    def set_wind(self, mean_mps: np.ndarray) -> None:
        """Change the mean wind (3,) m/s, world frame; Dryden gusts (WindSpec) continue on top."""
        self.wind.mean = np.asarray(mean_mps, dtype=float).reshape(3)
        self.wind.velocity = self.wind.mean + self.wind.gust
        self.wind.active = True
        self.bodies.wind_active = True
        self.bodies.wind[...] = self.wind.velocity[:, None]

    def platform_state(self, t: float | None = None) -> PlatformState:
        return self.robot.state(self.t if t is None else t)

    def pop_mocap(self) -> list[MocapFrame]:
        return self.mocap.pop(self.t)

    def step_to(self, t_end: float) -> None:
        """Advance in whole steps until the clock reaches t_end (it may pass it by < 1 step)."""
        while self.t < t_end - 1e-9:
            self._step()

    # --- one step ---------------------------------------------------------------------------

    def _step(self) -> None:
        b, c = self.bodies, self.controller
        if self._all_parked and not c.armed.any():
            self._advance_clock()
            if self._pad_idx.size:
                self._ride(self._pad_idx)
            self._after_step()
            return
        if self._hl_active and c._tick % c.position_every == 0:
            self._apply_high_level()
        commands = c.compute(b.state)
        near = self._near_surface(self._near_margin)
        if near and self._ground_effect:
            self._update_ground_effect()
        elif self._ge_set:
            b.thrust_factor[:] = self.motor_factor
            self._ge_set = False
        if self.wind.active and self._steps % self._wind_every == 0:
            b.wind[...] = self.wind.update(self._wind_every * self.dt)[:, None]
        b.step(commands)
        self._advance_clock()
        if self._resting_any:
            self._hold_resting()
        if near and self._near_surface(0.0):
            self._resolve_contact()
        self._after_step()

    def _advance_clock(self) -> None:
        self._steps += 1
        self.t = self._steps * self.dt

    def _after_step(self) -> None:
        if self._steps % self._pair_every == 0 and self.n > 1:
            self.pairs.update(self.t, self.bodies.state[POS], self._flying_mask)
        if self.mocap.due(self.t):
            self.mocap.capture(self.t, self.positions, self.quaternions)

    def _apply_high_level(self) -> None:
        pos, vel, acc, yaws = self.commander.evaluate(self.t)
        m = self.commander.active
        c = self.controller
        c.target_position[m] = pos[m]
        c.target_velocity[m] = vel[m]
        c.target_acceleration[m] = acc[m]
        c.target_yaw[m] = yaws[m]

    # --- surfaces ---------------------------------------------------------------------------

    def _near_surface(self, margin: float) -> bool:
        """Whether some airborne drone is lower than `margin` above the pad (or some resting
        drone has its motors on): only then can it touch a surface or feel ground effect."""
        if self._resting_any and self.controller.armed.any():
            return True  # spinning up on the floor or the pad
        if not self._flying_idx.size:
            return False
        if self._all_flying:
            lowest = self.positions[:, 2].min()
        else:
            lowest = self.positions[self._flying_idx, 2].min()
        return bool(lowest < self._pad_height + margin)

    def _distances_to_robot(self, platform: PlatformState) -> np.ndarray:
        rel = self.positions[:, 0:2] - platform.position[0:2]
        return np.hypot(rel[:, 0], rel[:, 1])

    def _update_ground_effect(self) -> None:
        platform = self.robot.state(self.t)
        heights = self.positions[:, 2]
        surface = surface_heights(self._distances_to_robot(platform), heights,
                                  self._pad_height, self._pad_radius)
        self.bodies.thrust_factor[:] = ground_effect_factor(
            heights - surface + ROTOR_PLANE_ABOVE_FEET_M, self.params.rotor_radius,
            self._ge_max) * self.motor_factor
        self._ge_set = True

    def _resolve_contact(self) -> None:
        platform = self.robot.state(self.t)
        distances = self._distances_to_robot(platform)
        over_robot = distances < max(self._robot_radius, self._pad_radius) + self.params.body_radius
        relative = self.velocities - np.where(over_robot[:, None], platform.velocity, 0.0)
        speeds = np.sqrt(np.einsum("ij,ij->i", relative, relative))
        outcome = classify_touch(self.positions[:, 2], distances, speeds, self._pad_height,
                                 self._pad_radius, self.scenario.pad.edge_margin_m,
                                 self._robot_radius, self.params.body_radius, self._crash_speed)
        flying = self.status == DroneStatus.FLYING
        changed = flying & (outcome != DroneStatus.FLYING)
        if not changed.any():
            return
        landed_pad = changed & (outcome == DroneStatus.LANDED_PAD)
        if landed_pad.any():
            self._land_on_pad(landed_pad, platform, record=True)
        landed_floor = changed & (outcome == DroneStatus.LANDED_FLOOR)
        if landed_floor.any():
            self._park(landed_floor, DroneStatus.LANDED_FLOOR, floor=True)
        crashed = changed & (outcome == DroneStatus.CRASHED)
        if crashed.any():
            self.controller.disable(crashed)
            self._park(crashed, DroneStatus.CRASHED, floor=False)
        self._refresh_sets()

    def _over_pad_at_start(self) -> np.ndarray:
        platform = self.robot.state(0.0)
        return ((self._distances_to_robot(platform) < self._pad_radius)
                & (np.abs(self.positions[:, 2] - self._pad_height) < 1e-3))

    def _land_on_pad(self, mask: np.ndarray, platform: PlatformState, record: bool) -> None:
        c, s = np.cos(platform.yaw), np.sin(platform.yaw)
        rel = self.positions[mask, 0:2] - platform.position[0:2]
        self._ride_xy[mask] = np.column_stack([c * rel[:, 0] + s * rel[:, 1],
                                               -s * rel[:, 0] + c * rel[:, 1]])
        self._ride_yaw[mask] = wrap_angle(yaw_of(self.quaternions[mask]) - platform.yaw)
        if record:
            self._ride_xy[mask] += self._touchdown_slide(mask, platform, c, s)
            self.touchdown_xy[mask] = self._ride_xy[mask]
            self.touchdown_time[mask] = self.t
            off = mask & (np.hypot(self._ride_xy[:, 0], self._ride_xy[:, 1])
                          > self._pad_radius - self.scenario.pad.edge_margin_m)
            if off.any():  # bounced or slid over the rim
                self.controller.disable(off)
                self._park(off, DroneStatus.CRASHED, floor=False)
                mask = mask & ~off
        self.status[mask] = DroneStatus.LANDED_PAD
        self._ride(np.flatnonzero(mask), platform)

    def _touchdown_slide(self, mask, platform: PlatformState, c: float, s: float) -> np.ndarray:
        """Where the strike moves each drone on the pad (platform frame, (M, 2) m): a slide
        with the horizontal speed relative to the pad, and a bounce scatter growing with the
        vertical impact speed (SimSpec.touchdown_scatter_m_per_mps)."""
        sim = self.scenario.sim
        relative = self.velocities[mask] - platform.velocity
        v_xy = np.column_stack([c * relative[:, 0] + s * relative[:, 1],
                                -s * relative[:, 0] + c * relative[:, 1]])
        speed = np.hypot(v_xy[:, 0], v_xy[:, 1])[:, None]
        slide = v_xy * speed / (2.0 * sim.pad_friction * GRAVITY)
        impact = np.maximum(-relative[:, 2], 0.0)[:, None]
        bounce = self._touchdown_rng.normal(0.0, 1.0, v_xy.shape) * (
            sim.touchdown_scatter_m_per_mps * impact)
        return slide + bounce

    def _park(self, mask: np.ndarray, status: DroneStatus, floor: bool) -> None:
        """Freeze these drones where they are (on the floor, upright, if `floor`)."""
        positions = self.positions[mask].copy()
        if floor:
            positions[:, 2] = 0.0
            self._rest_quaternion[mask] = quat_from_yaw(yaw_of(self.quaternions[mask]))
        else:
            positions[:, 2] = np.maximum(positions[:, 2], 0.0)
            self._rest_quaternion[mask] = self.quaternions[mask]
        self._rest_position[mask] = positions
        self.status[mask] = status
        idx = np.flatnonzero(mask)
        self._freeze(idx)

    def _freeze(self, idx: np.ndarray) -> None:
        self.positions[idx] = self._rest_position[idx]
        self.quaternions[idx] = self._rest_quaternion[idx]
        self.velocities[idx] = 0.0
        self.body_rates[idx] = 0.0

    def _ride(self, idx: np.ndarray, platform: PlatformState | None = None) -> None:
        """Pose drones on the pad from their platform-frame offsets."""
        platform = self.robot.state(self.t) if platform is None else platform
        c, s = np.cos(platform.yaw), np.sin(platform.yaw)
        x, y = self._ride_xy[idx, 0], self._ride_xy[idx, 1]
        self.positions[idx, 0] = platform.position[0] + c * x - s * y
        self.positions[idx, 1] = platform.position[1] + s * x + c * y
        self.positions[idx, 2] = self._pad_height
        self.quaternions[idx] = quat_from_yaw(platform.yaw + self._ride_yaw[idx])
        self.velocities[idx, 0] = platform.velocity[0] - platform.yaw_rate * (s * x + c * y)
        self.velocities[idx, 1] = platform.velocity[1] + platform.yaw_rate * (c * x - s * y)
        self.velocities[idx, 2] = 0.0
        self.body_rates[idx] = [0.0, 0.0, platform.yaw_rate]

    def _hold_resting(self) -> None:
        """After integration: resting drones stay put unless their thrust lifted them."""
        armed = self.controller.armed
        lifted = []
        for idx, surface in ((self._floor_idx, self._rest_position[self._floor_idx, 2]),
                             (self._pad_idx, self._pad_height)):
            if not idx.size:
                continue
            up = armed[idx] & (self.positions[idx, 2] > surface)
            lifted.append(idx[up])
            stay = idx[~up]
            if stay.size and idx is self._floor_idx:
                self._freeze(stay)
            elif stay.size:
                self._ride(stay)
        if self._crashed_idx.size:
            self._freeze(self._crashed_idx)
        lifted_idx = np.concatenate(lifted) if lifted else np.zeros(0, dtype=int)
        if lifted_idx.size:
            self.status[lifted_idx] = DroneStatus.FLYING
            self.touchdown_xy[lifted_idx] = np.nan
            self.touchdown_time[lifted_idx] = np.nan
            self._refresh_sets()

    def _refresh_sets(self) -> None:
        s = self.status
        self._flying_mask = s == DroneStatus.FLYING
        self._flying_idx = np.flatnonzero(self._flying_mask)
        self._floor_idx = np.flatnonzero((s == DroneStatus.IDLE) | (s == DroneStatus.LANDED_FLOOR))
        self._pad_idx = np.flatnonzero(s == DroneStatus.LANDED_PAD)
        self._crashed_idx = np.flatnonzero(s == DroneStatus.CRASHED)
        self._all_flying = self._flying_idx.size == self.n
        self._all_parked = self._flying_idx.size == 0
        self._resting_any = not self._all_flying
