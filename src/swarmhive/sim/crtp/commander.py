"""The generic commander's streamed setpoints (CRTP port 7, channel 0), as the firmware reads
and flies them.

Sources: crazyflie-firmware `src/modules/src/crtp_commander_generic.c` (the packet types and
their layouts), `controller_pid.c` and `position_controller_pid.c` (what each axis mode does:
`modeVelocity` axes track the velocity, a body-frame velocity is turned by the current yaw
estimate at every position-loop tick, a yaw rate moves the desired yaw), cflib
`crazyflie/commander.py` (what sends them). Every field is little-endian; angles on the wire
are degrees, yaw rates degrees per second, counter-clockwise positive (the legacy types 1, 2
and 5 carry the yaw rate negated, as the firmware reads them).

`decode(payload)` returns a `Streamed` setpoint, or a `Refused` one: a type the firmware does
not know (it zeroes the setpoint it hands the controller: the motors stop), a packet of the
wrong length (the firmware's decoder asserts, stops the motors and reboots), or a type the
simulated controller cannot fly (raw thrust: `cppmEmu`, `altHold`, `manual`). The simulated
firmware stops the motors on every refusal and says why (sim.crtp.firmware).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from swarmhive.mission.interface import Mode
from swarmhive.sim.crtp import wire
from swarmhive.sim.dynamics import GRAVITY

STOP, LEGACY_VELOCITY_WORLD, LEGACY_ZDISTANCE = (
    wire.SETPOINT_STOP, wire.SETPOINT_LEGACY_VELOCITY_WORLD, wire.SETPOINT_LEGACY_ZDISTANCE)
CPPM_EMU, ALT_HOLD, LEGACY_HOVER = (
    wire.SETPOINT_CPPM_EMU, wire.SETPOINT_ALT_HOLD, wire.SETPOINT_LEGACY_HOVER)
FULL_STATE, POSITION, VELOCITY_WORLD = (
    wire.SETPOINT_FULL_STATE, wire.SETPOINT_POSITION, wire.SETPOINT_VELOCITY_WORLD)
ZDISTANCE, HOVER, MANUAL = wire.SETPOINT_ZDISTANCE, wire.SETPOINT_HOVER, wire.SETPOINT_MANUAL
TYPE_NAMES = {STOP: "stop", LEGACY_VELOCITY_WORLD: "legacyVelocityWorld",
              LEGACY_ZDISTANCE: "legacyZDistance", CPPM_EMU: "cppmEmu", ALT_HOLD: "altHold",
              LEGACY_HOVER: "legacyHover", FULL_STATE: "fullState", POSITION: "position",
              VELOCITY_WORLD: "velocityWorld", ZDISTANCE: "zDistance", HOVER: "hover",
              MANUAL: "manual"}
# The firmware asserts these decoders' exact data length (the type byte not counted).
_LENGTHS = {LEGACY_VELOCITY_WORLD: 16, LEGACY_ZDISTANCE: 16, ALT_HOLD: 16, LEGACY_HOVER: 16,
            FULL_STATE: 28, VELOCITY_WORLD: 16, ZDISTANCE: 16, HOVER: 16, MANUAL: 15}
_THRUST_TYPES = (CPPM_EMU, ALT_HOLD, MANUAL)


@dataclass(frozen=True)
class Streamed:
    """One decoded setpoint. `velocity` m/s is in the world frame, or where `body_frame` in the
    frame turned by the drone's yaw (hover); `yaw` rad absolute, or None where `yaw_rate` rad/s
    acts; `tilt` (roll, pitch) rad, ZYX, for an attitude setpoint."""

    kind: str
    mode: Mode
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: float | None
    yaw_rate: float = 0.0
    body_frame: bool = False
    tilt: tuple[float, float] | None = None


@dataclass(frozen=True)
class Refused:
    """A setpoint packet the simulated drone does not fly: `kind` its type's name, `reason`
    one line for the drone's console and log."""

    kind: str
    reason: str


def decode(payload: bytes) -> Streamed | Refused:
    """The setpoint in one generic-commander payload (type byte first); STOP is a Streamed
    with Mode.IDLE."""
    kind = payload[0]
    data = payload[1:]
    name = TYPE_NAMES.get(kind, f"type {kind}")
    zero = np.zeros(3)
    if kind not in TYPE_NAMES:
        return Refused(name, f"unknown setpoint type {kind}: motors stopped (null setpoint)")
    expected = _LENGTHS.get(kind)
    if (expected is not None and len(data) != expected) or (kind == POSITION and len(data) < 16):
        return Refused(name, f"{name} setpoint of {len(data)} bytes: assert, motors stopped")
    if kind in _THRUST_TYPES:
        return Refused(name, f"{name} setpoints (raw thrust) are not simulated: motors stopped")
    if kind == STOP:
        return Streamed(name, Mode.IDLE, zero, zero, zero, 0.0)
    if kind == FULL_STATE:
        fields = struct.unpack_from("<hhhhhhhhhIhhh", data)
        mm = np.array(fields[:9], dtype=float) / 1000.0  # mm, mm/s, mm/s^2 on the wire
        yaw = wire.yaw_from_quaternion(*wire.decompress_quaternion(fields[9]))
        return Streamed(name, Mode.FULL_STATE, mm[0:3], mm[3:6], mm[6:9], yaw)
    a, b, c, d = struct.unpack_from("<ffff", data)
    if kind == POSITION:
        return Streamed(name, Mode.POSITION, np.array([a, b, c]), zero, zero, math.radians(d))
    legacy = -1.0 if kind in (LEGACY_VELOCITY_WORLD, LEGACY_ZDISTANCE, LEGACY_HOVER) else 1.0
    if kind in (VELOCITY_WORLD, LEGACY_VELOCITY_WORLD):  # vx, vy, vz, yaw rate
        return Streamed(name, Mode.VELOCITY, zero, np.array([a, b, c]), zero, None,
                        legacy * math.radians(d))
    if kind in (HOVER, LEGACY_HOVER):  # vx, vy (body), yaw rate, z
        return Streamed(name, Mode.HOVER, np.array([0.0, 0.0, d]), np.array([a, b, 0.0]), zero,
                        None, legacy * math.radians(c), body_frame=True)
    # zDistance: roll, pitch (deg, the firmware's legacy pitch sign), yaw rate, z
    return Streamed(name, Mode.ATTITUDE, np.array([0.0, 0.0, d]), zero, zero, None,
                    legacy * math.radians(c), tilt=(math.radians(a), -math.radians(b)))


def flown(setpoint: Streamed, position: np.ndarray, yaw_now: float, yaw_target: float
          ) -> tuple[Mode, np.ndarray, np.ndarray, np.ndarray, float]:
    """What the controller tracks for `setpoint` this tick: (mode, position m, velocity m/s,
    acceleration m/s^2, yaw rad), world frame, given the drone's estimated `position` and yaw
    `yaw_now` (rad) and the desired yaw a yaw-rate setpoint has reached, `yaw_target` (rad).
    Axes the mode does not track carry the estimate, so a watchdog holding the setpoint's
    position holds the drone where it is."""
    yaw = yaw_target if setpoint.yaw is None else setpoint.yaw
    if setpoint.mode in (Mode.FULL_STATE, Mode.POSITION, Mode.IDLE):
        return (setpoint.mode, setpoint.position.copy(), setpoint.velocity.copy(),
                setpoint.acceleration.copy(), yaw)
    target = position.copy()
    if setpoint.mode != Mode.VELOCITY:
        target[2] = setpoint.position[2]
    velocity = setpoint.velocity.copy()
    if setpoint.body_frame:
        c, s = math.cos(yaw_now), math.sin(yaw_now)
        velocity[0:2] = (c * velocity[0] - s * velocity[1], s * velocity[0] + c * velocity[1])
    acceleration = np.zeros(3)
    if setpoint.tilt is not None:
        acceleration[0:2] = hover_acceleration(*setpoint.tilt, yaw_now)
    return setpoint.mode, target, velocity, acceleration, yaw


def hover_acceleration(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(2,) m/s^2: the horizontal acceleration of a thrust that holds the height, tilted by
    roll, pitch (rad, ZYX) at heading yaw (rad): gravity times the body z axis's horizontal
    part over its vertical one."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    z_body = np.array([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr])
    return GRAVITY * z_body[0:2] / z_body[2]
