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
The generic commander's other setpoints (sim.crtp.commander): VELOCITY tracks the velocity on
all three axes and HOVER on x and y with the height held, as the firmware's `modeVelocity`
axes do (the position error does not act on them, the velocity loop tracks the setpoint);
ATTITUDE tilts the thrust as a roll / pitch setpoint does, with the height held.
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
_CONJUGATE_PRODUCT_MAP_3 = CONJUGATE_PRODUCT_MAP.reshape(4, 4, 4)  # (a, b, result)
# Each (a, result) pair takes exactly one component b of the second factor, with sign +-1:
# conj(a) (x) b = sum_a a[a] * sign[a, r] * b[index[a, r]].
_RIGHT_INDEX = np.argmax(_CONJUGATE_PRODUCT_MAP_3 != 0.0, axis=1).ravel()  # (16,) over (a, r)
_RIGHT_SIGN = np.take_along_axis(_CONJUGATE_PRODUCT_MAP_3, _RIGHT_INDEX.reshape(4, 1, 4),
                                 axis=1).reshape(16, 1)
assert np.all(np.count_nonzero(_CONJUGATE_PRODUCT_MAP_3, axis=1) == 1)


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
        self._use_pos_integral = bool(np.any(self.ki_pos != 0.0))
        self.vel_integral_limit = g["vel_integral_limit_mps"]
        # Collective thrust limit per unit mass: what the rotors can give at full speed.
        self.max_specific_thrust = 4.0 * params.thrust_coeff * params.rotor_max**2 / params.mass
        self.rotor_min_sq = params.rotor_min**2
        self.rotor_max_sq = params.rotor_max**2
        # The mixer inverts u = (MIX_GEOMETRY @ r2) * mix_scale; fold 1 / mix_scale into gains.
        self._thrust_to_mix = 1.0 / params.mix_scale[0]
        self._rate_gain_mix = self.kp_rate / params.mix_scale[1:4]
        self._two_kp_att = 2.0 * self.kp_att
        self._rotor_max_sq_armed = np.zeros(n)
        self.modes = np.full(n, int(Mode.IDLE))
        self._level = np.zeros(n, dtype=bool)
        self._any_level = False
        self._velocity_axes = np.zeros((3, n), dtype=bool)  # axes whose velocity is tracked
        self._any_velocity = False
        self._attitude = np.zeros(n, dtype=bool)
        self._any_attitude = False
        self.cut_latched = np.zeros(n, dtype=bool)
        self.disabled = np.zeros(n, dtype=bool)  # broken (crashed): motors never run again
        self.armed = np.zeros(n, dtype=bool)
        self._target = np.zeros((10, n))  # position, velocity, acceleration, yaw
        self._target_p, self._target_v = self._target[0:3], self._target[3:6]
        self._target_a, self._target_yaw = self._target[6:9], self._target[9]
        self.target_position, self.target_velocity = self._target_p.T, self._target_v.T
        self.target_acceleration, self.target_yaw = self._target_a.T, self._target_yaw
        self.pos_integral = np.zeros((3, n))
        self.vel_integral = np.zeros((3, n))
        self.desired_quaternion = np.zeros((4, n))
        self.desired_quaternion[3] = 1.0
        # conj(q) (x) q_des is linear in q for the q_des held between position-loop ticks:
        # error[r] = sum_i q[i] right[i, r], right (4, 4, N) signed copies of q_des.
        self._right = np.empty((4, 4, n))
        self._right_flat = self._right.reshape(16, n)
        self._update_right()
        self._error = np.empty((4, n))
        self._error_v, self._error_w = self._error[0:3], self._error[3]
        self._squared = np.empty((4, n))
        self._rate_cmd = np.empty((3, n))  # body rates commanded, rad/s
        self._yaw_cmd = self._rate_cmd[2]
        self._signed_gain = np.empty((3, n))
        self._state_rows: tuple = (None,)
        self._yaw_half, self._tilt = np.empty((2, n)), np.empty((3, n))
        self._tilt_products = np.empty((2, 3, n))
        # Position-loop work arrays and their row views.
        self._pos_error, self._v_cmd, self._v_error, self._f, self._work = np.empty((5, 3, n))
        self._v_cmd_xy, self._v_cmd_z = self._v_cmd[0:2], self._v_cmd[2]
        self._f_xy, self._f_z = self._f[0:2], self._f[2]
        self._limit, self._tilt_limit = np.empty((2, n))
        self.specific_thrust = np.zeros(n)  # m/s^2, collective thrust / mass
        self._u = np.zeros((4, n))  # mixer input, scaled by 1 / mix_scale
        self._u_rates = self._u[1:4]
        self._tick = 0
        self.rotor_commands = np.zeros((4, n))

    def set_setpoints(self, modes: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                      accelerations: np.ndarray, yaws: np.ndarray) -> None:
        """Hold these setpoints until the next call. POSITION ignores velocity/acceleration;
        VELOCITY and HOVER use the velocity (and HOVER the position's z); ATTITUDE the
        acceleration's x, y (the tilt) and the position's z."""
        modes = np.asarray(modes, dtype=int)
        self.cut_latched |= modes == Mode.CUT
        self.cut_latched &= modes != Mode.IDLE
        full = modes == Mode.FULL_STATE
        velocity = (modes == Mode.VELOCITY) | (modes == Mode.HOVER)
        attitude = modes == Mode.ATTITUDE
        self._target_p[...] = np.asarray(positions, dtype=float).T
        self._target_v[...] = np.where(full | velocity, np.asarray(velocities, dtype=float).T,
                                       0.0)
        self._target_a[...] = np.where(full | attitude,
                                       np.asarray(accelerations, dtype=float).T, 0.0)
        self._target_yaw[...] = yaws
        self._level = modes == Mode.LEVEL
        self._any_level = bool(self._level.any())
        self._velocity_axes[0:2] = velocity
        self._velocity_axes[2] = modes == Mode.VELOCITY
        self._any_velocity = bool(velocity.any())
        self._attitude = attitude
        self._any_attitude = bool(attitude.any())
        armed = ((modes == Mode.FULL_STATE) | (modes == Mode.POSITION) | self._level)
        armed |= velocity | attitude
        armed &= ~self.cut_latched
        armed &= ~self.disabled
        newly = armed & ~self.armed
        self.pos_integral[:, newly] = 0.0
        self.vel_integral[:, newly] = 0.0
        if self._any_velocity or self._any_attitude:
            # No position integral where the position does not act, and no horizontal
            # velocity integral under a tilt setpoint: none winds up for the next setpoint.
            self.pos_integral[self._velocity_axes] = 0.0
            self.pos_integral[0:2, attitude] = 0.0
            self.vel_integral[0:2, attitude] = 0.0
        self.armed = armed
        self._rotor_max_sq_armed = np.where(armed, self.rotor_max_sq, 0.0)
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
        dt, v_cmd, f, work = self.position_dt, self._v_cmd, self._f, self._work
        error = np.subtract(self._target_p, positions, out=self._pos_error)
        np.multiply(self.kp_pos, error, out=v_cmd)
        if self._any_velocity:  # velocity-tracked axes: the setpoint is the velocity command
            v_cmd[self._velocity_axes] = 0.0
        v_cmd += self._target_v
        if self._use_pos_integral:
            self.pos_integral += error * dt
            if self._any_velocity:
                self.pos_integral[self._velocity_axes] = 0.0
            np.minimum(self.pos_integral, self.pos_integral_limit, out=self.pos_integral)
            np.maximum(self.pos_integral, -self.pos_integral_limit, out=self.pos_integral)
            v_cmd += self.ki_pos * self.pos_integral
        # Velocity limits as the firmware's xyVelMax / zVelMax.
        v_xy, v_z, limit = self._v_cmd_xy, self._v_cmd_z, self._limit
        np.hypot(v_cmd[0], v_cmd[1], out=limit)
        np.maximum(limit, 1e-9, out=limit)
        np.divide(self.max_velocity, limit, out=limit)
        v_xy *= np.minimum(limit, 1.0, out=limit)
        np.minimum(v_z, self.max_climb, out=v_z)
        np.maximum(v_z, -self.max_climb, out=v_z)
        v_error = np.subtract(v_cmd, velocities, out=self._v_error)
        self.vel_integral += np.multiply(v_error, dt, out=work)
        np.minimum(self.vel_integral, self.vel_integral_limit, out=self.vel_integral)
        np.maximum(self.vel_integral, -self.vel_integral_limit, out=self.vel_integral)
        np.multiply(self.kp_vel, v_error, out=f)  # specific thrust vector, m/s^2
        f += np.multiply(self.ki_vel, self.vel_integral, out=work)
        f += self._target_a
        if self._any_level:  # level attitude: no horizontal thrust, the height loop alone
            f[0:2, self._level] = 0.0
        f_xy, f_z = self._f_xy, self._f_z
        f_z += GRAVITY
        np.maximum(f_z, 0.2 * GRAVITY, out=f_z)
        if self._any_attitude:  # the tilt asked for, whatever the height loop's thrust
            att = self._attitude
            f[0:2, att] = self._target_a[0:2, att] * (f_z[att] / GRAVITY)
        # Tilt limit: shorten the horizontal part so the thrust stays within max tilt.
        np.hypot(f[0], f[1], out=limit)
        np.maximum(limit, 1e-9, out=limit)
        np.divide(np.multiply(f_z, self.tan_tilt, out=self._tilt_limit), limit, out=limit)
        f_xy *= np.minimum(limit, 1.0, out=limit)
        magnitude = np.sqrt(np.einsum("ij,ij->j", f, f))
        self.specific_thrust = np.minimum(magnitude, self.max_specific_thrust)
        self._u[0] = self.specific_thrust * self._thrust_to_mix
        # Desired attitude = yaw (x) tilt: yaw about world z, then the shortest rotation taking z
        # to the thrust direction in the yawed frame (no Euler angles, no singularity short of
        # thrust pointing down). With c, s = cos, sin(yaw / 2) and z = f / |f| this reduces to
        # q = (s z0 - c z1, c z0 + s z1, s (1 + z2), c (1 + z2)) / sqrt(2 (1 + z2)).
        half = 0.5 * self._target_yaw
        sc, tilt = self._yaw_half, self._tilt  # sc = (s, c) / sqrt(2 |f| lift), tilt (f0, f1, lift)
        np.sin(half, out=sc[0])
        np.cos(half, out=sc[1])
        tilt[0:2] = f[0:2]
        lift = np.add(magnitude, f[2], out=tilt[2])
        sc *= 1.0 / np.sqrt(2.0 * magnitude * lift)
        products = np.multiply(sc[:, None, :], tilt[None, :, :], out=self._tilt_products)
        q = self.desired_quaternion
        np.subtract(products[0, 0], products[1, 1], out=q[0])  # s f0 - c f1
        np.add(products[1, 0], products[0, 1], out=q[1])  # c f0 + s f1
        q[2:4] = products[:, 2]  # (s, c) lift
        self._update_right()

    def _update_right(self) -> None:
        """The signed copies of q_des that make the attitude error linear in q (see compute)."""
        self.desired_quaternion.take(_RIGHT_INDEX, axis=0, out=self._right_flat, mode="clip")
        self._right_flat *= _RIGHT_SIGN

    def compute(self, state: np.ndarray) -> np.ndarray:
        """One controller tick at dt on `RigidBodies.state` (13, N): rotor-speed commands (4, N)
        within the rotor limits (zero for drones not armed)."""
        if state is not self._state_rows[0]:  # views of the rows, made once per state array
            self._state_rows = (state, state[POS], state[VEL], state[QUAT], state[RATES])
        _, positions, velocities, quaternions, rates = self._state_rows
        if self._tick % self.position_every == 0:
            self.position_loop(positions, velocities)
        self._tick += 1
        # conj(q) (x) q_des: the rotation from the current to the desired attitude, body frame;
        # its vector part times 2 sign(w) is the small-angle attitude error (rad).
        np.einsum("irn,in->rn", self._right, quaternions, out=self._error)
        rate_cmd, yaw_cmd, gain = self._rate_cmd, self._yaw_cmd, self._signed_gain
        np.copysign(self._two_kp_att, self._error_w, out=gain)
        np.multiply(self._error_v, gain, out=rate_cmd)
        np.minimum(yaw_cmd, self.max_yaw_rate, out=yaw_cmd)
        np.maximum(yaw_cmd, -self.max_yaw_rate, out=yaw_cmd)
        rate_cmd -= rates
        np.multiply(rate_cmd, self._rate_gain_mix, out=self._u_rates)
        squared = np.dot(MIX_GEOMETRY_INV, self._u, out=self._squared)
        np.maximum(squared, self.rotor_min_sq, out=squared)
        np.minimum(squared, self._rotor_max_sq_armed, out=squared)  # 0 where not armed
        np.sqrt(squared, out=self.rotor_commands)
        return self.rotor_commands
