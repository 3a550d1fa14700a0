"""The controller each Crazyflie runs onboard, vectorised over the swarm.

In the spirit of the Crazyflie firmware's PID controller (crazyflie-firmware
`src/modules/src/controller/position_controller_pid.c`, `attitude_pid_controller.c`): a position
PI loop gives a velocity command (clipped to the velocity limit), a velocity PI loop gives an
acceleration, which with gravity becomes a thrust vector (tilt-limited); the attitude loop turns
the quaternion error into body-rate commands and the rate loop into angular accelerations; the
mixer ("power distribution") maps collective thrust and angular accelerations to rotor speeds.
As in the firmware, the position and velocity loops run at 100 Hz and attitude, rate and mixer
at the simulation rate (500 Hz, the firmware's attitude rate).

Setpoints (as the ground station streams them, `mission.interface.Mode`): FULL_STATE tracks
position, velocity and acceleration feed-forward and yaw; POSITION tracks position and yaw;
IDLE is disarmed (motors stopped, integrators reset); CUT stops the motors at once and latches
until the drone is sent IDLE (the firmware's emergency stop also needs a reset).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import ControllerGains
from swarmhive.mission.interface import Mode
from swarmhive.sim.dynamics import GRAVITY, MIX_GEOMETRY_INV, POS, QUAT, RATES, VEL, VehicleArrays

POSITION_LOOP_HZ = 100.0  # firmware: POSITION_RATE = RATE_100_HZ (stabilizer_types.h)


def _conjugate_product_map() -> np.ndarray:
    """(16, 4): outer(a, b).ravel() @ M = conj(a) (x) b for quaternions (x, y, z, w)."""
    m = np.zeros((4, 4, 4))
    basis = np.eye(4)
    for i in range(4):
        for j in range(4):
            a, b = basis[i] * np.array([-1.0, -1.0, -1.0, 1.0]), basis[j]
            av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
            m[i, j, :3] = aw * bv + bw * av + np.cross(av, bv)
            m[i, j, 3] = aw * bw - av @ bv
    return m.reshape(16, 4)


CONJUGATE_PRODUCT_MAP = _conjugate_product_map()
CONJUGATE_PRODUCT_MAP_T = np.ascontiguousarray(CONJUGATE_PRODUCT_MAP.T)  # (4, 16)


def _gain_array(gains: list[ControllerGains], name: str) -> np.ndarray:
    """(N,) for scalar gains, (3, N) for per-axis gains: rows are axes, as the state is."""
    return np.ascontiguousarray(np.array([getattr(g, name) for g in gains], dtype=float).T)


class OnboardController:
    """Cascaded PID for N drones. `compute(state)` returns rotor-speed commands (4, N) rad/s.

    Internally arrays are (k, N), as `RigidBodies.state`; the `target_*` attributes are (N, k)
    views of them.
    """

    def __init__(self, params: VehicleArrays, gains: list[ControllerGains], dt: float):
        n = params.n
        self.params = params
        self.dt = float(dt)
        self.position_every = max(1, int(round(1.0 / (POSITION_LOOP_HZ * self.dt))))
        self.position_dt = self.position_every * self.dt
        g = {name: _gain_array(gains, name) for name in ControllerGains.model_fields}
        self.kp_pos, self.ki_pos = g["kp_pos"], g["ki_pos"]
        self.kp_vel, self.ki_vel = g["kp_vel"], g["ki_vel"]
        self.kp_att, self.kp_rate = g["kp_att"], g["kp_rate"]
        self.tan_tilt = np.tan(g["max_tilt_rad"])
        self.max_velocity = g["max_velocity_mps"]
        self.max_climb = g["max_climb_rate_mps"]
        self.max_yaw_rate = g["max_yaw_rate_rad_s"]
        self.pos_integral_limit = g["pos_integral_limit_m"]
        self.vel_integral_limit = g["vel_integral_limit_mps"]
        # Collective thrust limit per unit mass: what the rotors can give at full speed.
        self.max_specific_thrust = 4.0 * params.thrust_coeff * params.rotor_max**2 / params.mass
        self.rotor_min_sq = params.rotor_min**2
        self.rotor_max_sq = params.rotor_max**2
        # The mixer inverts u = (MIX_GEOMETRY @ r2) * mix_scale; fold 1 / mix_scale into gains.
        self._thrust_to_mix = 1.0 / params.mix_scale[0]
        self._rate_gain_mix = self.kp_rate / params.mix_scale[1:4]
        self.modes = np.full(n, int(Mode.IDLE))
        self.cut_latched = np.zeros(n, dtype=bool)
        self.disabled = np.zeros(n, dtype=bool)  # broken (crashed): motors never run again
        self.armed = np.zeros(n, dtype=bool)
        self._armed_mask = np.zeros(n)
        self._target = np.zeros((10, n))  # position, velocity, acceleration, yaw
        self._target_p, self._target_v = self._target[0:3], self._target[3:6]
        self._target_a, self._target_yaw = self._target[6:9], self._target[9]
        self.target_position, self.target_velocity = self._target_p.T, self._target_v.T
        self.target_acceleration, self.target_yaw = self._target_a.T, self._target_yaw
        self.pos_integral = np.zeros((3, n))
        self.vel_integral = np.zeros((3, n))
        self.desired_quaternion = np.zeros((4, n))
        self.desired_quaternion[3] = 1.0
        self.specific_thrust = np.zeros(n)  # m/s^2, collective thrust / mass
        self._u = np.zeros((4, n))  # mixer input, scaled by 1 / mix_scale
        self._tick = 0
        self.rotor_commands = np.zeros((4, n))

    def set_setpoints(self, modes: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                      accelerations: np.ndarray, yaws: np.ndarray) -> None:
        """Hold these setpoints until the next call. POSITION ignores velocity/acceleration."""
        modes = np.asarray(modes, dtype=int)
        self.cut_latched |= modes == Mode.CUT
        self.cut_latched &= modes != Mode.IDLE
        full = modes == Mode.FULL_STATE
        self._target_p[...] = np.asarray(positions, dtype=float).T
        self._target_v[...] = np.where(full, np.asarray(velocities, dtype=float).T, 0.0)
        self._target_a[...] = np.where(full, np.asarray(accelerations, dtype=float).T, 0.0)
        self._target_yaw[...] = yaws
        armed = ((modes == Mode.FULL_STATE) | (modes == Mode.POSITION)) & ~self.cut_latched
        armed &= ~self.disabled
        newly = armed & ~self.armed
        self.pos_integral[:, newly] = 0.0
        self.vel_integral[:, newly] = 0.0
        self.armed = armed
        self._armed_mask = armed.astype(float)
        self.modes = modes

    def disable(self, mask: np.ndarray) -> None:
        """Stop these drones' motors for good (the world calls this when they crash)."""
        self.disabled |= mask
        self.set_setpoints(self.modes, self.target_position.copy(),
                           self.target_velocity.copy(), self.target_acceleration.copy(),
                           self.target_yaw.copy())

    def position_loop(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """100 Hz: position and velocity PI -> desired attitude and collective thrust.

        positions, velocities: (3, N) rows of the state."""
        dt = self.position_dt
        error = self._target_p - positions
        self.pos_integral += error * dt
        np.clip(self.pos_integral, -self.pos_integral_limit, self.pos_integral_limit,
                out=self.pos_integral)
        v_cmd = self.kp_pos * error + self.ki_pos * self.pos_integral + self._target_v
        # Velocity limits as the firmware's xyVelMax / zVelMax.
        speed_xy = np.hypot(v_cmd[0], v_cmd[1])
        v_cmd[0:2] *= np.minimum(1.0, self.max_velocity / np.maximum(speed_xy, 1e-9))
        np.clip(v_cmd[2], -self.max_climb, self.max_climb, out=v_cmd[2])
        v_error = v_cmd - velocities
        self.vel_integral += v_error * dt
        np.clip(self.vel_integral, -self.vel_integral_limit, self.vel_integral_limit,
                out=self.vel_integral)
        thrust = self.kp_vel * v_error + self.ki_vel * self.vel_integral + self._target_a
        thrust[2] = np.maximum(thrust[2] + GRAVITY, 0.2 * GRAVITY)
        # Tilt limit: shorten the horizontal part so the thrust stays within max tilt.
        horizontal = np.hypot(thrust[0], thrust[1])
        limit = thrust[2] * self.tan_tilt
        thrust[0:2] *= np.minimum(1.0, limit / np.maximum(horizontal, 1e-9))
        magnitude = np.sqrt(np.einsum("ij,ij->j", thrust, thrust))
        self.specific_thrust = np.minimum(magnitude, self.max_specific_thrust)
        self._u[0] = self.specific_thrust * self._thrust_to_mix
        # Desired attitude: yaw about world z, then the tilt taking z to the thrust direction in
        # the yawed frame (a quaternion from two vectors, no Euler angles, no singularity).
        z = thrust / magnitude
        c, s = np.cos(0.5 * self._target_yaw), np.sin(0.5 * self._target_yaw)
        cos_yaw, sin_yaw = c * c - s * s, 2.0 * s * c
        bx = cos_yaw * z[0] + sin_yaw * z[1]  # z expressed in the yawed frame
        by = -sin_yaw * z[0] + cos_yaw * z[1]
        tw = 1.0 + z[2]
        norm = np.sqrt(bx * bx + by * by + tw * tw)
        tx, ty, tw = -by / norm, bx / norm, tw / norm
        q = self.desired_quaternion  # yaw (x) tilt, yaw = (0, 0, s, c)
        q[0] = c * tx - s * ty
        q[1] = c * ty + s * tx
        q[2] = s * tw
        q[3] = c * tw

    def compute(self, state: np.ndarray) -> np.ndarray:
        """One controller tick at dt on `RigidBodies.state` (13, N): rotor-speed commands (4, N)
        within the rotor limits (zero for drones not armed)."""
        if self._tick % self.position_every == 0:
            self.position_loop(state[POS], state[VEL])
        self._tick += 1
        q, qd = state[QUAT], self.desired_quaternion
        # Rotation from desired to current attitude, in the body frame.
        error = CONJUGATE_PRODUCT_MAP_T @ (qd[:, None, :] * q[None, :, :]).reshape(16, -1)
        rate_cmd = error[0:3] * (np.copysign(2.0, error[3]) * -self.kp_att)
        np.minimum(rate_cmd[2], self.max_yaw_rate, out=rate_cmd[2])
        np.maximum(rate_cmd[2], -self.max_yaw_rate, out=rate_cmd[2])
        u = self._u
        rate_cmd -= state[RATES]
        np.multiply(rate_cmd, self._rate_gain_mix, out=u[1:4])
        squared = MIX_GEOMETRY_INV @ u
        np.maximum(squared, self.rotor_min_sq, out=squared)
        np.minimum(squared, self.rotor_max_sq, out=squared)
        np.sqrt(squared, out=self.rotor_commands)
        self.rotor_commands *= self._armed_mask
        return self.rotor_commands
