"""The vehicles: airframes, their onboard controllers and the swarm's drones."""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from swarmhive.config.base import (
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    Vector3,
)

# Max thrust over weight: the Crazyflie 2.1 is 1.8, camera drones 2-4, racing quads 10-15. Past
# this, a typo in thrust_coeff or rotor_speed_max_rad_s (rad/s given as rpm, say) is likelier
# than an airframe.
MAX_THRUST_TO_WEIGHT = 20.0


class VehicleType(StrictModel):
    """A quadrotor airframe in X configuration. Rotor i sits at angle 45 + 90 i degrees."""

    mass_kg: PositiveFloat
    arm_length_m: PositiveFloat  # centre to rotor axis
    body_radius_m: PositiveFloat  # collision radius: the sphere that holds frame and props
    inertia_kgm2: Vector3  # principal moments Ixx, Iyy, Izz about the body axes
    thrust_coeff: PositiveFloat  # N / (rad/s)^2: thrust of one rotor = k_f * omega^2
    torque_coeff: PositiveFloat  # N m / (rad/s)^2: yaw reaction torque = k_m * omega^2
    rotor_speed_max_rad_s: PositiveFloat
    rotor_speed_min_rad_s: NonNegativeFloat = 0.0
    motor_time_constant_s: PositiveFloat  # first-order lag of the rotor speed
    rotor_radius_m: PositiveFloat  # for the ground-effect model
    drag_coeff: Vector3 = (0.0, 0.0, 0.0)  # N / (m/s), linear drag along body x, y, z
    camera_mount_m: Vector3 = (0.0, 0.0, 0.0)  # camera position in the body frame (leader only)

    @model_validator(mode="after")
    def _physical(self) -> VehicleType:
        # A principal moment of inertia is positive; drag only ever takes energy away; the
        # rotors' speed range is not empty.
        if min(self.inertia_kgm2) <= 0:
            raise ValueError(f"inertia_kgm2: each principal moment must be positive, got "
                             f"{list(self.inertia_kgm2)}")
        if min(self.drag_coeff) < 0:
            raise ValueError(f"drag_coeff: each coefficient must be 0 or more, got "
                             f"{list(self.drag_coeff)}")
        if self.rotor_speed_min_rad_s >= self.rotor_speed_max_rad_s:
            raise ValueError("rotor_speed_min_rad_s: must be below rotor_speed_max_rad_s")
        return self

    @model_validator(mode="after")
    def _thrust_to_weight(self) -> VehicleType:
        # A product, not **2: a float's power raises OverflowError past 1e154 rad/s.
        max_thrust = 4 * self.thrust_coeff * self.rotor_speed_max_rad_s * self.rotor_speed_max_rad_s
        weight = self.mass_kg * 9.81
        if max_thrust <= weight:
            raise ValueError(
                f"max thrust {max_thrust:.3f} N cannot lift {self.mass_kg} kg "
                "(raise thrust_coeff or rotor_speed_max_rad_s)"
            )
        if max_thrust > MAX_THRUST_TO_WEIGHT * weight:
            raise ValueError(
                f"rotor_speed_max_rad_s: max thrust {max_thrust:.3g} N is "
                f"{max_thrust / weight:.3g} times the weight, past the {MAX_THRUST_TO_WEIGHT:g} "
                "of any multirotor built (check thrust_coeff and rotor_speed_max_rad_s)"
            )
        return self


class ControllerGains(StrictModel):
    """The onboard cascaded controller (position -> velocity -> attitude -> rate), per vehicle.

    Defaults are the Crazyflie firmware's PID defaults converted to SI (position_controller_pid.c:
    pos kp 2; vel kp 25 deg/(m/s) -> g tan(25 deg) = 4.6 m/s^2 per m/s, ki 1 deg/(m s) -> 0.17;
    z vel kp 25 / ki 15 thrust units -> ~7 / ~4 m/s^2; xyVelMax = zVelMax = 1 m/s; rpLimit
    20 deg), with attitude and rate gains tuned for the simulated 30 ms motor lag (sim.controller).
    """

    kp_pos: Vector3 = (2.0, 2.0, 2.0)  # 1/s, position error -> velocity command
    ki_pos: Vector3 = (0.0, 0.0, 0.0)  # 1/s^2 (firmware z 0.5 winds up while vel-limited)
    kp_vel: Vector3 = (4.6, 4.6, 7.0)  # 1/s, velocity error -> acceleration
    ki_vel: Vector3 = (0.17, 0.17, 2.0)  # 1/s^2
    kp_att: Vector3 = (8.0, 8.0, 4.0)  # 1/s, attitude error -> body-rate command
    kp_rate: Vector3 = (25.0, 25.0, 15.0)  # 1/s, rate error -> angular acceleration
    max_tilt_rad: PositiveFloat = 0.35  # firmware rpLimit 20 deg
    max_velocity_mps: PositiveFloat = 1.0  # firmware xyVelMax
    max_climb_rate_mps: PositiveFloat = 1.0  # firmware zVelMax
    max_yaw_rate_rad_s: PositiveFloat = 3.5  # ~200 deg/s
    pos_integral_limit_m: PositiveFloat = 2.0  # anti-windup, m s
    vel_integral_limit_mps: PositiveFloat = 1.0  # anti-windup, m

    @model_validator(mode="after")
    def _stable_signs(self) -> ControllerGains:
        # A negative gain pushes away from the setpoint: every proportional gain is positive,
        # every integral gain 0 (off) or more.
        for name in ("kp_pos", "kp_vel", "kp_att", "kp_rate", "ki_pos", "ki_vel"):
            gains = getattr(self, name)
            if min(gains) < 0 or (name.startswith("kp") and min(gains) == 0):
                bound = "positive" if name.startswith("kp") else "0 or more"
                raise ValueError(f"{name}: each gain must be {bound}, got {list(gains)}")
        return self


class DroneSpec(StrictModel):
    name: str
    role: Literal["leader", "follower"]
    vehicle: str  # key into Scenario.vehicles


