"""Rigid-body quadrotor dynamics, vectorised over N drones of mixed vehicle types.

State of drone i (world frame, z up; body frame x forward, y left, z up):
    position p (m), velocity v (m/s), attitude quaternion q (x, y, z, w; body -> world),
    body rates omega (rad/s, body frame), rotor speeds r (rad/s, 4 rotors).

Forces: thrust k_f r^2 along body z per rotor (times a ground-effect factor), gravity, linear
drag -c (v - wind) (body coefficients along world axes, see RigidBodies). Moments: arm x
thrust, yaw reaction k_m r^2 with spin directions (+1, -1, +1, -1), gyroscopic -omega x J omega.
Rotors follow a first-order lag dr/dt = (r_cmd - r) / tau, solved exactly over a step (r_cmd is
held for the step), so the RK4 stages see the exact rotor speeds at t, t + h/2 and t + h.

Speed: a step is ~30 numpy calls whatever N, on contiguous (k, N) rows, into preallocated work
arrays through views made once. Each RK4 stage is four calls: gather pairs of state rows, multiply
them (the 23 distinct products of [omega, q] the quadratic terms need, velocity times a constant
row of ones, 1 * 1 for gravity), scale the thrust and gyroscopic products per drone, and one
constant (13, 34) matrix (times the stage length) over those products plus the per-step drag and
rotor wrench rows; no scipy Rotation in the loop (see _product_plan).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmhive.config import VehicleType

GRAVITY = 9.81  # m/s^2
ROTOR_DIRECTIONS = np.array([1.0, -1.0, 1.0, -1.0])  # yaw torque sign per rotor (as rotorpy)
ROTOR_ANGLES = np.deg2rad([45.0, 135.0, 225.0, 315.0])  # X frame: rotor i at 45 + 90 i degrees

# Rows of `RigidBodies.state`: position, velocity, body rates, quaternion (x, y, z, w). Rates
# before the quaternion so that the rows multiplied by per-drone factors (velocity: thrust,
# rates: gyroscopic coefficients) are adjacent, and [rates, quaternion] is one block.
POS, VEL, RATES, QUAT = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 13)
# Indices into the outer product of u = state[6:13] = [wx, wy, wz, qx, qy, qz, qw] with itself.
_WX, _WY, _WZ, _QX, _QY, _QZ, _QW = range(7)


def _quadratic_map() -> np.ndarray:
    """(49, 13): outer(u, u).ravel() @ M = [0 (3), z_b (3), (wy wz, wz wx, wx wy), dq/dt (4)]."""
    m = np.zeros((7, 7, 13))
    # Body z axis, third column of R(q), in homogeneous form (exact for unit q).
    m[_QX, _QZ, 3] += 2.0
    m[_QW, _QY, 3] += 2.0
    m[_QY, _QZ, 4] += 2.0
    m[_QW, _QX, 4] -= 2.0
    m[_QW, _QW, 5] += 1.0
    m[_QX, _QX, 5] -= 1.0
    m[_QY, _QY, 5] -= 1.0
    m[_QZ, _QZ, 5] += 1.0
    # dq/dt = 0.5 q (x) (omega, 0).
    m[_QW, _WX, 9] += 0.5
    m[_QY, _WZ, 9] += 0.5
    m[_QZ, _WY, 9] -= 0.5
    m[_QW, _WY, 10] += 0.5
    m[_QZ, _WX, 10] += 0.5
    m[_QX, _WZ, 10] -= 0.5
    m[_QW, _WZ, 11] += 0.5
    m[_QX, _WY, 11] += 0.5
    m[_QY, _WX, 11] -= 0.5
    m[_QX, _WX, 12] -= 0.5
    m[_QY, _WY, 12] -= 0.5
    m[_QZ, _WZ, 12] -= 0.5
    # Gyroscopic products.
    m[_WY, _WZ, 6] = 1.0
    m[_WZ, _WX, 7] = 1.0
    m[_WX, _WY, 8] = 1.0
    return m.reshape(49, 13)


QUADRATIC_MAP = _quadratic_map()
QUADRATIC_MAP_T = np.ascontiguousarray(QUADRATIC_MAP.T)  # (13, 49) for the (13, N) layout


def _product_plan() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How `RigidBodies.derivative` forms d(state)/dt as one constant (13, 34) matrix times 34
    per-drone products, which are:
        0:8    the q_i q_j of the body z axis (scaled by thrust per unit mass),
        8:11   the omega_i omega_j of the gyroscopic terms (scaled by the inertia ratios),
        11:23  the q_i omega_j of dq/dt,
        23:26  velocity times the constant 1 (row 13 of the RK4 work rows): d(position)/dt,
        26     1 * 1, for gravity,
        27:30  drag (m/s^2), written by `step`,
        30:34  the rotor wrench [T/m (not used here), angular accelerations], written by `step`.
    Returns the state rows gathered for products 0:27 (2, 27), the (13, 34) matrix, and for
    products 8:11 which inertia ratio (0, 1, 2) scales each. These 23 distinct products are all
    that QUADRATIC_MAP uses: half of forming all 49, and no separate scale or add per stage."""
    m = QUADRATIC_MAP.reshape(7, 7, 13)
    iu, ju = np.triu_indices(7)
    folded = np.where((iu == ju)[:, None], m[iu, ju], m[iu, ju] + m[ju, iu])  # (28, 13)
    groups = [np.flatnonzero(np.any(folded[:, cols] != 0.0, axis=1))
              for cols in (slice(3, 6), slice(6, 9), slice(9, 13))]
    pairs = np.concatenate(groups)
    assert len(pairs) == len(np.unique(pairs)) == 23  # each product feeds one group of rows
    rows = np.concatenate([np.stack([iu[pairs], ju[pairs]]) + RATES.start,
                           np.stack([np.arange(VEL.start, VEL.stop), np.full(3, 13)]),
                           [[13], [13]]], axis=1)
    matrix = np.zeros((13, 34))
    matrix[:, 0:23] = folded[pairs].T
    matrix[POS, 23:26] = np.eye(3)
    matrix[5, 26] = -GRAVITY
    matrix[VEL, 27:30] = np.eye(3)
    matrix[RATES, 31:34] = np.eye(3)
    gyro_axis = np.argmax(folded[groups[1], 6:9] != 0.0, axis=1)
    return rows, matrix, gyro_axis


PRODUCT_ROWS, PRODUCT_MAP, _GYRO_AXIS = _product_plan()
# Per rotor: thrust, roll moment arm (y), pitch moment arm (-x), yaw torque sign; unit arm.
MIX_GEOMETRY = np.vstack([np.ones(4), np.sin(ROTOR_ANGLES), -np.cos(ROTOR_ANGLES),
                          ROTOR_DIRECTIONS])
MIX_GEOMETRY_INV = np.linalg.inv(MIX_GEOMETRY)


@dataclass(frozen=True)
class VehicleArrays:
    """Per-drone parameters, each an array over the N drones (SI units)."""

    mass: np.ndarray  # (N,)
    inertia: np.ndarray  # (N, 3) principal moments
    thrust_coeff: np.ndarray  # (N,)
    torque_coeff: np.ndarray  # (N,)
    arm_length: np.ndarray  # (N,)
    motor_tau: np.ndarray  # (N,)
    rotor_min: np.ndarray  # (N,)
    rotor_max: np.ndarray  # (N,)
    rotor_radius: np.ndarray  # (N,)
    body_radius: np.ndarray  # (N,)
    drag: np.ndarray  # (N, 3) N/(m/s) along body x, y, z
    # Rotor speeds squared r2 (4, N) -> u = [T/m, Mx/Ixx, My/Iyy, Mz/Izz] (4, N) is
    # u = (MIX_GEOMETRY @ r2) * mix_scale: the X geometry is shared, the scale per drone.
    mix_scale: np.ndarray  # (4, N): k_f/m, l k_f/Ixx, l k_f/Iyy, k_m/Izz
    gyro_coeff: np.ndarray  # (N, 3): ((Iyy-Izz)/Ixx, (Izz-Ixx)/Iyy, (Ixx-Iyy)/Izz)

    @property
    def n(self) -> int:
        return len(self.mass)

    @classmethod
    def from_types(cls, vehicles: list[VehicleType]) -> VehicleArrays:
        def col(name: str) -> np.ndarray:
            return np.array([getattr(v, name) for v in vehicles], dtype=float)

        mass, kf, km, arm = col("mass_kg"), col("thrust_coeff"), col("torque_coeff"), col(
            "arm_length_m")
        inertia = np.array([v.inertia_kgm2 for v in vehicles], dtype=float)
        drag = np.array([v.drag_coeff for v in vehicles], dtype=float)
        ixx, iyy, izz = inertia.T
        scale = np.vstack([kf / mass, arm * kf / ixx, arm * kf / iyy, km / izz])
        gyro = np.column_stack([(iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz])
        return cls(mass, inertia, kf, km, arm, col("motor_time_constant_s"),
                   col("rotor_speed_min_rad_s"), col("rotor_speed_max_rad_s"),
                   col("rotor_radius_m"), col("body_radius_m"), drag, scale, gyro)

    def hover_rotor_speed(self) -> np.ndarray:
        """(N,) rad/s: rotor speed whose thrust holds the weight out of ground effect."""
        return np.sqrt(self.mass * GRAVITY / (4.0 * self.thrust_coeff))


def ground_effect_factor(height_m: np.ndarray, rotor_radius: np.ndarray,
                         max_factor: float = 1.6) -> np.ndarray:
    """Cheeseman-Bennett thrust ratio T_IGE / T_OGE = 1 / (1 - (R / 4z)^2) for rotor plane height z
    above a surface (Cheeseman and Bennett 1955, NACA TN 3217), clipped at `max_factor` because
    the potential-flow formula diverges as z -> R/4 (measured ratios near 1.5 at z ~ R, e.g.
    Sanchez-Cuevas et al. 2017)."""
    ratio = rotor_radius / (4.0 * np.maximum(height_m, 1e-6))
    return np.minimum(1.0 / np.maximum(1.0 - ratio * ratio, 1.0 / max_factor), max_factor)


class RigidBodies:
    """The N-drone state and its fixed-step RK4 integrator.

    `state` is (13, N), one row per component so that every operation runs on contiguous rows:
    position (POS), velocity (VEL), body rates (RATES), quaternion x, y, z, w (QUAT). `rotor` is
    (4, N). The (N, k) views `positions`, `velocities`, `quaternions`, `body_rates`,
    `rotor_speeds` alias them (writes go through).
    """

    def __init__(self, params: VehicleArrays, dt: float):
        self.params = params
        self.dt = float(dt)
        n = params.n
        # RK4 workspace: the state and its four stage derivatives in one block, so that the
        # final update is a single matrix product over it. Row 13 is the constant 1 of the
        # state (0 in the derivatives), which makes d(position)/dt one of the products.
        self._block = np.zeros((5, 14, n))
        self._block_flat = self._block.reshape(5, 14 * n)
        self._block[0, 13] = 1.0
        self.state = self._block[0, :13]
        self._k = self._block[1:]
        self.state[12] = 1.0
        self._products = np.zeros((3, 34, n))  # see _product_plan; filled per step
        self.wind = np.zeros((3, n))  # m/s world frame, air velocity at each drone
        self.wind_active = False  # set when `wind` is not all zero
        self.thrust_factor = np.ones(n)  # ground effect multiplier on thrust, set per step
        # Rotor speeds at t, t + h/2, t + h over a step; those at t + h are `rotor` for the next.
        self._rotors, self._squares = np.zeros((2, 3, 4, n))
        self.rotor = self._rotors[2]
        self.positions = self.state[POS].T
        self.velocities = self.state[VEL].T
        self.quaternions = self.state[QUAT].T
        self.body_rates = self.state[RATES].T
        self.rotor_speeds = self.rotor.T
        # Drag -c v / m with the body coefficients applied along world axes: exact for a level
        # drone and within (1 - cos tilt) * (c_z - c_xy) otherwise, a few % of a small force.
        self._drag_world = np.ascontiguousarray((-params.drag / params.mass[:, None]).T)
        self._has_drag = bool(np.any(params.drag != 0.0))
        # Per stage (t, t + h/2, t + h) the products of _product_plan: rows 0:11 scaled by
        # `_scale` (thrust per unit mass, then the gyroscopic inertia ratios), rows 27:34 drag
        # and the rotor wrench, written in place by `step`.
        self._scale = np.empty((3, 11, n))
        self._scale[:, 8:11] = params.gyro_coeff.T[_GYRO_AXIS]
        self._factors = np.empty((2, PRODUCT_ROWS.shape[1], n))  # gathered pairs of rows
        self._steps = 0
        # Exact motor lag over 0, h/2, h: r(t) = c + (r0 - c) exp(-t / tau).
        self._decay = np.exp(-np.array([0.0, 0.5, 1.0])[:, None, None] * self.dt
                             / params.motor_tau[None, None, :])
        self._stage = np.zeros((14, n))
        self._stage[13] = 1.0
        self._lag = np.empty((4, n))
        self._wrench = self._products[:, 30:34]  # (3, 4, N) [T/m, angular accelerations]
        h = self.dt
        # The stages come out as increments h/2 k1, h/2 k2, h k3, h k4 (the step length folded
        # into the constant matrix saves a multiply per stage); RK4 weights on those.
        self._half_map, self._full_map = 0.5 * h * PRODUCT_MAP, h * PRODUCT_MAP
        self._final_weights = np.array([1.0, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0])
        self._views()

    def _views(self) -> None:
        """Slices of the work arrays that `step` uses, made once (a slice costs as much as a small
        numpy operation, and a step would otherwise make ~40)."""
        x, k, stage, p, scale = self._block[0], self._k, self._stage, self._products, self._scale
        u = self._wrench
        self._thrust_rows, self._thrust_scale, self._drag_products = (
            u[:, 0:1], scale[:, 0:8], p[:, 27:30])
        self._velocity_rows, self._air = self.state[VEL], np.empty((3, self.params.n))
        self._final_out = stage.reshape(-1)
        # Per RK4 evaluation: gathered-from rows, derivative out, its increment (added to x for
        # the next stage's rows, None for the last), products, their scaled rows, step map.
        self._evals = [
            (source.take, k[i, :13], k[i] if i < 3 else None, p[s], p[s, 0:27], p[s, 0:11],
             scale[s], self._half_map if i < 2 else self._full_map)
            for i, (source, s) in enumerate([(x, 0), (stage, 1), (stage, 1), (stage, 2)])]

    def derivative(self, x: np.ndarray, stage: int, out: np.ndarray,
                   step_map: np.ndarray | None = None) -> np.ndarray:
        """d(state)/dt (13, N) at `x`, the state rows followed by a row of ones (14, N), with the
        rotor wrench of RK `stage` (0: t, 1: t + h/2, 2: t + h) set by `step`; gravity and drag
        are held over the step. With `step_map` (PRODUCT_MAP times a step length) it returns
        that step length times the derivative."""
        factors, products = self._factors, self._products[stage]
        # mode="clip": the rows are in range, and the default mode would buffer `out`.
        np.take(x, PRODUCT_ROWS, axis=0, out=factors, mode="clip")
        np.multiply(factors[0], factors[1], out=products[0:PRODUCT_ROWS.shape[1]])
        products[0:11] *= self._scale[stage]
        return np.dot(PRODUCT_MAP if step_map is None else step_map, products, out=out)

    def specific_wrench(self, rotor_speeds: np.ndarray) -> np.ndarray:
        """Rotor speeds (..., 4, N) rad/s -> (..., 4, N) [T/m (no ground effect), angular acc]."""
        return (MIX_GEOMETRY @ (rotor_speeds * rotor_speeds)) * self.params.mix_scale

    def step(self, rotor_commands: np.ndarray) -> None:
        """Advance one step of dt with rotor-speed commands (4, N) rad/s held over the step.

        Commands must lie within [rotor_min, rotor_max] (the controller's mixer clips them).
        Gravity and drag are evaluated at the start of the step and held over it (drag is
        < 5 % of weight at our speeds, so this first-order splitting error is ~1e-4 of
        the force); thrust, torques, attitude and rates are integrated by RK4.
        """
        rotors, squares, u = self._rotors, self._squares, self._wrench  # at t, t + h/2, t + h
        np.subtract(self.rotor, rotor_commands, out=self._lag)
        np.multiply(self._lag, self._decay, out=rotors)
        rotors += rotor_commands
        np.multiply(rotors, rotors, out=squares)
        np.matmul(MIX_GEOMETRY, squares, out=u)  # as specific_wrench, into buffers
        u *= self.params.mix_scale
        np.multiply(self._thrust_rows, self.thrust_factor, out=self._thrust_scale)
        if self._has_drag:  # held over the step: the same in the three stages
            air = self._velocity_rows
            if self.wind_active:
                air = np.subtract(air, self.wind, out=self._air)
            np.multiply(air, self._drag_world, out=self._drag_products)
        # RK4, as `derivative` four times, inlined over the prepared views.
        x, stage, factors, first, second = (self._block[0], self._stage, self._factors,
                                            self._factors[0], self._factors[1])
        multiply, dot, add = np.multiply, np.dot, np.add
        for take, out, increment, products, formed, scaled, scale, step_map in self._evals:
            take(PRODUCT_ROWS, axis=0, out=factors, mode="clip")  # ndarray.take: no wrapper
            multiply(first, second, out=formed)
            scaled *= scale
            dot(step_map, products, out=out)
            if increment is not None:
                add(x, increment, out=stage)
        dot(self._final_weights, self._block_flat, out=self._final_out)
        x[...] = stage
        self._steps += 1
        if self._steps % 8 == 0:  # RK4 keeps |q| within 1e-12 per step; renormalise now and then
            self.normalize()

    def normalize(self) -> None:
        q = self.state[QUAT]
        q /= np.sqrt(np.einsum("ij,ij->j", q, q))
