"""One simulated Crazyflie's onboard software, as cflib sees it over CRTP.

`SimulatedCrazyflie.handle(datagram, t)` answers one CRTP packet; `update(t, state)` gives it
the simulated drone's true state; `setpoint(t)` is what its onboard commander hands the
simulated controller (a `mission.interface.Mode` and a full-state setpoint); `log_packets(t)`
the log data due. It touches no socket and no world, so it is testable packet by packet.

Modelled as the firmware does (commander.c, crtp_commander_high_level.c, supervisor.c):
- streamed setpoints (every generic-commander type a stock firmware flies: stop, velocity
  world, hover, zDistance, position, full state, their legacy forms; see sim.crtp.commander)
  take over from the high-level commander; `notify_setpoint_stop` hands control back to it,
  holding where the drone was sent; a yaw rate moves the desired yaw while the setpoint is
  fresh; raw-thrust setpoints (cppmEmu, altHold, manual, attitude / thrust on port 3), unknown
  types and malformed packets stop the motors, are counted in `refused` and said once per
  kind on the drone's console (cflib `cf.console`) and in the log;
- the commander watchdog on streamed setpoints: the one onboard model of every simulated
  drone (sim.onboard, config.FirmwareSpec), applied by the server over the whole swarm; here
  only the commander's own state follows it (a stock drone's low-level source is off once the
  watchdog has stopped its motors); the emergency-stop watchdog, once pinged, locks the drone
  if the pings stop for 1 s;
- takeoff / land / go_to / stop from the high-level commander (see `planner`);
- extpos / extpose / emergency stop on the localization port, arm / emergency stop on the
  supervisor port; an emergency stop locks the drone (motors off until the sim restarts);
- the supervisor (supervisor.c): a stock Crazyflie 2.1 arms itself; with
  `firmware.motors_require_arming` motors run only after an arming request. Once the motors
  have been stopped for 2 s (the is-flying hysteresis) the drone counts as landed, and 3 s later
  (the landing timeout) the supervisor resets and disarms it: the next flight arms again. An
  armed drone that does not fly within 30 s is disarmed too (the pre-flight timeout);
- the commander's priorities (commander.c): a streamed setpoint, the stop setpoint included,
  outranks the high-level commander until `notify_setpoint_stop` relaxes the priority, so a
  high-level takeoff after a stop setpoint is not flown until then.
Simplification: the onboard state estimate is the simulator's true state; extpos feeds only
the Kalman position variances (a scalar Kalman update per axis), which is what cflib's
"wait for the estimator" watches. Without extpos the variances grow, and never converge.
"""

from __future__ import annotations

import logging
import math
import struct
from collections import Counter
from dataclasses import dataclass

import numpy as np

from swarmhive.config import FirmwareSpec
from swarmhive.geometry import wrap_angle
from swarmhive.mission.interface import Mode
from swarmhive.sim.crtp import commander, tables, wire
from swarmhive.sim.high_level import Segment

logger = logging.getLogger(__name__)

INITIAL_POSITION_VARIANCE = (1e4, 1e4, 1.0)  # m^2: stdDevInitialPosition_xy = 100, _z = 1
ESTOP_WATCHDOG_S = 1.0  # locSrv emergency-stop watchdog timeout (crtp_localization_service.c)
POSITION_VARIANCE_GROWTH = 0.01  # m^2/s without position measurements (dead-reckoning drift)
IS_FLYING_HYSTERESIS_S = 2.0  # supervisor.c: motors idle this long before "not flying"
LANDING_TIMEOUT_S = 3.0  # platform_defaults.h LANDING_TIMEOUT_MS: landed this long: disarmed
ENOENT, EACCES, EINVAL = 2, 13, 22  # errno values the firmware's param service answers with
PREFLIGHT_TIMEOUT_S = 30.0  # PREFLIGHT_TIMEOUT_MS: armed and not flown this long: disarmed


@dataclass(frozen=True)
class DroneState:
    """The simulated drone's true state, world frame: position (m), velocity (m/s),
    quaternion (x, y, z, w)."""

    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray


class SimulatedCrazyflie:
    """The onboard protocol stack and commanders of one drone; `vbat_v` its battery (V)."""

    def __init__(self, name: str, vbat_v: float = 4.0, extpos_timeout_s: float = 0.5,
                 firmware: FirmwareSpec | None = None):
        self.name = name
        self.firmware = FirmwareSpec() if firmware is None else firmware
        self.vbat_v = vbat_v
        self.extpos_timeout_s = extpos_timeout_s
        self.params = {e.full_name: value for e, value in tables.PARAM_TOC}
        self.log = tables.LogService()
        self.state = DroneState(np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
        self.variance = np.array(INITIAL_POSITION_VARIANCE)
        self.last_extpos: np.ndarray | None = None
        self.last_extpos_t = -math.inf
        self.armed = not self.firmware.motors_require_arming  # auto-arming: armed at boot
        self.locked = False  # emergency-stopped
        self._armed_t = 0.0  # when the last arming request armed it
        self._motors_t = -math.inf  # last time its motors ran (the is-flying check)
        self._flown = False  # motors have run since it was armed
        self.low_priority = False  # a streamed setpoint outranks the high-level commander
        self.arming_requests = 0  # arming / disarming requests received
        # commander: "off" motors stopped, "low" streamed setpoints, "high" HL commander
        self.source = "off"
        self.low: commander.Streamed | None = None
        self.last_low_t = -math.inf
        self.yaw_target = 0.0  # rad: the desired yaw a yaw-rate setpoint moves
        self._yaw_t = 0.0
        self.refused: Counter[str] = Counter()  # setpoints not flown, by packet type
        self.segment: Segment | None = None
        self.hold = (np.zeros(3), 0.0)  # HL hold position and yaw when no segment runs
        self.estop_deadline = math.inf  # armed by the first emergency-stop-watchdog packet
        self.packets_received = 0
        self._t = 0.0

    # --- the simulator side -----------------------------------------------------------------
    def update(self, t: float, state: DroneState) -> None:
        """Advance the onboard estimator and watchdogs to time t (s) with the true state."""
        dt = max(t - self._t, 0.0)
        self._t = t
        self.state = state
        self.variance = self.variance + POSITION_VARIANCE_GROWTH * dt
        if (self.firmware.link_loss == "stock" and self.source == "low"
                and t - self.last_low_t > self.firmware.watchdog_shutdown_s):
            self.source = "off"
        if t > self.estop_deadline:
            self._emergency_stop()
        self._supervise(t)

    def _supervise(self, t: float) -> None:
        """The supervisor's arming states: landed then reset (disarmed), pre-flight timeout."""
        if self.flying:
            self._motors_t, self._flown = t, True
        elif not self.armed or self.locked:
            return
        elif self._flown and t - self._motors_t > IS_FLYING_HYSTERESIS_S + LANDING_TIMEOUT_S:
            self._reset_arming()  # landed, then reset: "Disarming"
        elif (not self._flown and self.firmware.motors_require_arming
              and t - self._armed_t > PREFLIGHT_TIMEOUT_S):
            self._reset_arming()

    def _reset_arming(self) -> None:
        self.armed = not self.firmware.motors_require_arming  # auto-arming arms again at once
        self._flown = False
        self._motors_t = -math.inf

    def _request_arming(self, arm: bool, t: float) -> None:
        """An arming (or disarming) request; a locked drone refuses both."""
        self.arming_requests += 1
        if self.locked:
            return
        if arm and not self.armed:
            self.armed, self._armed_t, self._flown = True, t, False
        elif not arm:
            self.source, self.segment = "off", None  # disarming stops the motors
            self._reset_arming()

    def setpoint(self, t: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, float]:
        """(mode, position m, velocity m/s, acceleration m/s^2, yaw rad) for the controller."""
        zero = np.zeros(3)
        if self.locked:
            return Mode.CUT, self.state.position.copy(), zero, zero, 0.0
        if not self.armed:  # the supervisor hands the controller the null setpoint
            return Mode.IDLE, self.state.position.copy(), zero, zero, 0.0
        if self.source == "low" and self.low is not None:
            if self.low.yaw is None:
                # The firmware's stabilizer zeroes a stale setpoint's yaw rate (the commander
                # watchdog's level phase): the yaw stops moving with it.
                if t - self.last_low_t <= self.firmware.watchdog_level_s:
                    self.yaw_target = wrap_angle(self.yaw_target
                                                 + self.low.yaw_rate * (t - self._yaw_t))
                self._yaw_t = t
            mode, position, velocity, acceleration, yaw = commander.flown(
                self.low, self.state.position, self._yaw_now(), self.yaw_target)
            return mode, position, velocity, acceleration, yaw
        if self.source == "high":
            if self.segment is not None:
                position, velocity, acceleration, yaw = self.segment.evaluate(t)
                if self.segment.finished(t):
                    self.hold, self.segment = (self.segment.end.copy(), self.segment.yaw1), None
                return Mode.FULL_STATE, position, velocity, acceleration, yaw
            return Mode.FULL_STATE, self.hold[0].copy(), zero, zero, self.hold[1]
        return Mode.IDLE, self.state.position.copy(), zero, zero, 0.0

    def setpoint_age(self, t: float) -> float:
        """Seconds since the last streamed setpoint while they drive the drone; 0 otherwise."""
        return t - self.last_low_t if self.source == "low" and self.flying else 0.0

    def _yaw_now(self) -> float:
        return wire.yaw_from_quaternion(*self.state.quaternion)

    def _commanded_yaw(self, t: float) -> float:
        """The yaw (rad) the drone is being held to: where a yaw rate starts from."""
        if self.source == "low" and self.low is not None:
            return self.yaw_target if self.low.yaw is None else self.low.yaw
        if self.source == "high":
            return self.segment.evaluate(t)[3] if self.segment is not None else self.hold[1]
        return self._yaw_now()

    @property
    def flying(self) -> bool:
        """Its motors run: a commander drives it and the supervisor lets it."""
        return self.source != "off" and self.armed and not self.locked

    def log_values(self) -> dict[str, float]:
        x, y, z, w = (float(v) for v in self.state.quaternion)
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = wire.yaw_from_quaternion(x, y, z, w)
        p, v = self.state.position, self.state.velocity
        level = min(max((self.vbat_v - 3.0) / 1.2, 0.0), 1.0) * 100  # 3.0 V empty, 4.2 V full
        low = self.vbat_v < self.params["pm.lowVoltage"]
        return {
            "stateEstimate.x": p[0], "stateEstimate.y": p[1], "stateEstimate.z": p[2],
            "stateEstimate.vx": v[0], "stateEstimate.vy": v[1], "stateEstimate.vz": v[2],
            # the firmware logs attitude in degrees with pitch sign flipped (legacy convention)
            "stateEstimate.roll": math.degrees(roll), "stateEstimate.pitch": -math.degrees(pitch),
            "stateEstimate.yaw": math.degrees(yaw),
            "stateEstimate.qx": x, "stateEstimate.qy": y, "stateEstimate.qz": z,
            "stateEstimate.qw": w,
            "pm.vbat": self.vbat_v, "pm.state": 3 if low else 0, "pm.batteryLevel": level,
            "kalman.varPX": self.variance[0], "kalman.varPY": self.variance[1],
            "kalman.varPZ": self.variance[2],
            "supervisor.info": self.supervisor_bits(), "sys.armed": int(self.armed),
        }

    def log_packets(self, t: float) -> list[bytes]:
        return self.log.due_packets(t, self.log_values())

    def supervisor_bits(self) -> int:
        """supervisor.info as supervisor.c's updateLogData sets it."""
        bits = 0
        if not self.locked and not self.armed:
            bits |= 1 << wire.SUP_BIT_CAN_BE_ARMED  # pre-flight checks passed
        if self.armed:
            bits |= 1 << wire.SUP_BIT_IS_ARMED
        if not self.firmware.motors_require_arming:
            bits |= 1 << wire.SUP_BIT_AUTO_ARMED
        if self.armed and not self.locked:
            bits |= 1 << wire.SUP_BIT_CAN_FLY  # ready to fly, flying or landed
            if self._t - self._motors_t < IS_FLYING_HYSTERESIS_S:
                bits |= 1 << wire.SUP_BIT_IS_FLYING
        if self.locked:
            bits |= 1 << wire.SUP_BIT_IS_LOCKED
        return bits

    # --- the radio side ---------------------------------------------------------------------
    def handle(self, datagram: bytes, t: float) -> list[bytes]:
        """Answer one CRTP datagram received at time t (s); returns the reply datagrams."""
        if not datagram:
            return []
        self.packets_received += 1
        if datagram[0] == wire.NULL_HEADER:
            return [bytes([wire.header(wire.PORT_LINK, 3)])]
        port, channel = wire.split_header(datagram[0])
        payload = datagram[1:]
        handler = {
            wire.PORT_LINK: self._link, wire.PORT_PLATFORM: self._platform,
            wire.PORT_LOG: self._log, wire.PORT_PARAM: self._param, wire.PORT_MEM: self._mem,
            wire.PORT_COMMANDER_GENERIC: self._generic, wire.PORT_SETPOINT_HL: self._high_level,
            wire.PORT_LOCALIZATION: self._localization, wire.PORT_SUPERVISOR: self._supervisor,
            wire.PORT_COMMANDER: self._rpyt,
        }.get(port)
        if handler is None or (not payload and port != wire.PORT_LINK):
            return []
        return handler(channel, payload, t) or []

    def _link(self, channel, payload, t):
        if channel == wire.LINK_CH_ECHO:
            return [wire.packet(wire.PORT_LINK, channel, payload)]
        if channel == wire.LINK_CH_SOURCE:
            return [wire.packet(wire.PORT_LINK, channel, wire.FIRMWARE_MAGIC)]
        return []

    def _platform(self, channel, payload, t):
        if channel == 1 and payload[0] == 0:  # version: protocol
            return [wire.packet(wire.PORT_PLATFORM, 1, bytes([0, wire.PROTOCOL_VERSION]))]
        if channel == 1 and payload[0] == 1:  # version: firmware name
            return [wire.packet(wire.PORT_PLATFORM, 1, b"\x01swarmhive-sim")]
        if channel == 0 and payload[0] == 1 and len(payload) > 1:  # legacy arming request
            self._request_arming(bool(payload[1]), t)
        return []

    def _log(self, channel, payload, t):
        if channel == wire.LOG_CH_TOC:
            reply = tables.toc_reply(wire.PORT_LOG, payload, tables.LOG_ITEMS, tables.LOG_CRC)
            return [reply] if reply else []
        if channel == wire.LOG_CH_SETTINGS:
            return self.log.handle_settings(payload, t)
        return []

    def _mem(self, channel, payload, t):
        if channel == wire.MEM_CH_INFO and payload[0] == wire.MEM_CMD_INFO_NBR:
            return [wire.packet(wire.PORT_MEM, channel, bytes([wire.MEM_CMD_INFO_NBR, 0]))]
        return []

    def _param(self, channel, payload, t):
        if channel == wire.PARAM_CH_TOC:
            reply = tables.toc_reply(wire.PORT_PARAM, payload, tables.PARAM_ITEMS,
                                     tables.PARAM_CRC)
            return [reply] if reply else []
        if channel in (wire.PARAM_CH_READ, wire.PARAM_CH_WRITE) and len(payload) >= 2:
            # param_logic.c (TOC v2): an unknown id is answered with ENOENT; a write is echoed
            # as received once stored, a write to a read-only parameter is not answered.
            index = payload[0] | payload[1] << 8
            if index >= len(tables.PARAM_TOC):
                return [wire.packet(wire.PORT_PARAM, channel, payload[:2] + bytes([ENOENT]))]
            entry = tables.PARAM_TOC[index][0]
            code = wire.PARAM_TYPES[entry.ctype][1]
            if channel == wire.PARAM_CH_WRITE:
                if entry.read_only or len(payload) < 2 + struct.calcsize(code):
                    return []
                self._set_param(entry.full_name, struct.unpack_from(code, payload, 2)[0], t)
                return [wire.packet(wire.PORT_PARAM, channel, payload)]
            return [wire.packet(wire.PORT_PARAM, channel,
                                payload[:2] + b"\0" + self._packed(entry, code))]
        if channel == wire.PARAM_CH_MISC:
            return self._param_misc(payload, t)
        return []

    def _packed(self, entry, code):
        value = self.params[entry.full_name]
        return struct.pack(code, float(value) if code[-1] == "f" else int(value))

    def _param_misc(self, payload, t):
        cmd = payload[0]
        if cmd == wire.PARAM_MISC_SET_BY_NAME:
            # paramSetByName: the request is answered with its type byte replaced by an error
            # code (0, ENOENT unknown, EINVAL wrong type, EACCES read-only), cut after it.
            parts = payload[1:].split(b"\0", 2)
            if len(parts) < 3 or not parts[2]:
                return []
            full_name = f"{parts[0].decode(errors='replace')}.{parts[1].decode(errors='replace')}"
            head = payload[:1 + len(parts[0]) + 1 + len(parts[1]) + 1]
            found = [e for e, _ in tables.PARAM_TOC if e.full_name == full_name]
            error = 0
            if not found:
                error = ENOENT
            elif parts[2][0] != wire.PARAM_TYPES[found[0].ctype][0]:
                error = EINVAL
            elif found[0].read_only:
                error = EACCES
            else:
                code = wire.PARAM_TYPES[found[0].ctype][1]
                if len(parts[2]) < 1 + struct.calcsize(code):
                    return []
                self._set_param(full_name, struct.unpack_from(code, parts[2], 1)[0], t)
            return [wire.packet(wire.PORT_PARAM, wire.PARAM_CH_MISC, head + bytes([error]))]
        if cmd in (wire.PARAM_MISC_GET_DEFAULT_V2, wire.PARAM_MISC_GET_EXTENDED_TYPE_V2):
            index = payload[1] | payload[2] << 8
            if index >= len(tables.PARAM_TOC):
                return [wire.packet(wire.PORT_PARAM, wire.PARAM_CH_MISC, payload[:3] + b"\x02")]
            entry, default = tables.PARAM_TOC[index]
            code = wire.PARAM_TYPES[entry.ctype][1]
            value = b"\0" if cmd == wire.PARAM_MISC_GET_EXTENDED_TYPE_V2 else struct.pack(
                code, float(default) if code[-1] == "f" else int(default))
            return [wire.packet(wire.PORT_PARAM, wire.PARAM_CH_MISC, payload[:3] + b"\0" + value)]
        return []

    def _set_param(self, full_name: str, value, t: float) -> None:
        self.params[full_name] = value
        if full_name == "kalman.resetEstimation" and value:
            self.variance = np.array(INITIAL_POSITION_VARIANCE)
            self.params[full_name] = 0  # the firmware clears the flag once it has reset
        if full_name == "stabilizer.stop" and value:
            self.source = "off"

    # --- commanders ---------------------------------------------------------------------------
    def _accept_low(self, setpoint: commander.Streamed, t: float) -> None:
        if self.params["stabilizer.stop"]:
            return
        if setpoint.yaw is None and (self.source != "low" or self.low is None
                                     or self.low.yaw is not None):
            self.yaw_target, self._yaw_t = self._commanded_yaw(t), t
        self.low, self.last_low_t = setpoint, t
        self.source, self.low_priority = "low", True
        self.segment = None

    def _generic(self, channel, payload, t):
        if channel == wire.GENERIC_CH_META:
            if payload[0] == wire.META_NOTIFY_SETPOINT_STOP:
                self.low_priority = False  # commanderRelaxPriority
                if self.source == "low":
                    _, position, _, _, yaw = self.setpoint(t)
                    self.hold, self.source = (position.copy(), yaw), "high"
            return []
        if channel != wire.GENERIC_CH_SETPOINT:
            return []  # the firmware's generic port has no other channel
        decoded = commander.decode(payload)
        if isinstance(decoded, commander.Refused):
            return self._refuse(decoded)
        if decoded.mode == Mode.IDLE:  # the stop setpoint
            self.source, self.segment, self.low_priority = "off", None, True
        else:
            self._accept_low(decoded, t)
        return []

    def _rpyt(self, channel, payload, t):
        # Attitude / thrust setpoints (crtp_commander_rpyt.c): the all-zero one cflib sends on
        # close_link (and as an unlock) stops the motors, as zero thrust does; raw thrust is not
        # simulated.
        if len(payload) >= 14 and not any(payload):
            self.source = "off" if self.source == "low" else self.source
            self.low_priority = True
            return []
        return self._refuse(commander.Refused(
            "rpyt", "roll/pitch/yaw-rate/thrust setpoints are not simulated: motors stopped"))

    def _refuse(self, refused: commander.Refused) -> list[bytes]:
        """Stop the motors on a setpoint this drone does not fly; say so the first time."""
        self.source, self.segment, self.low_priority = "off", None, True
        self.refused[refused.kind] += 1
        if self.refused[refused.kind] > 1:
            return []
        logger.warning("%s: %s", self.name, refused.reason)
        text = f"SIM: {refused.reason}\n".encode()
        return [wire.packet(wire.PORT_CONSOLE, 0, text[i:i + 30])
                for i in range(0, len(text), 30)]

    def _start_segment(self, kind, target, yaw, duration_s, t):
        if (self.params["stabilizer.stop"] or not self.params["commander.enHighLevel"]
                or self.low_priority):
            return  # a streamed setpoint outranks the planner's until notify_setpoint_stop
        if self.source == "high" and self.segment is not None:
            start, _, _, yaw0 = self.segment.evaluate(t)
        elif self.source == "high":
            start, yaw0 = self.hold
        else:  # start from the state estimate, as crtpCommanderHighLevelTellState does
            start = self.state.position.copy()
            yaw0 = wire.yaw_from_quaternion(*self.state.quaternion)
        yaw1 = yaw0 if yaw is None else yaw
        self.segment = Segment(t, duration_s, np.array(start, float), np.array(target, float),
                               yaw0, wrap_angle(yaw1), kind)
        self.source = "high"

    def _high_level(self, channel, payload, t):
        cmd = payload[0]
        position = self.state.position
        if cmd in (wire.HL_TAKEOFF_2, wire.HL_LAND_2) and len(payload) >= 15:
            _, height, yaw, use_current_yaw, duration = struct.unpack_from("<Bff?f", payload, 1)
            target = [position[0], position[1], height]
            if self.source == "high":
                base = self.segment.evaluate(t)[0] if self.segment else self.hold[0]
                target = [base[0], base[1], height]
            kind = "takeoff" if cmd == wire.HL_TAKEOFF_2 else "land"
            self._start_segment(kind, target, None if use_current_yaw else yaw, duration, t)
        elif cmd in (wire.HL_GO_TO, wire.HL_GO_TO_2):
            linear_offset = 1 if cmd == wire.HL_GO_TO_2 else 0
            fmt_offset = 3 + linear_offset
            relative = bool(payload[2])
            x, y, z, yaw, duration = struct.unpack_from("<fffff", payload, fmt_offset)
            goal = np.array([x, y, z])
            if relative:
                goal = goal + (self.segment.end if self.segment else position)
            self._start_segment("goto", goal, yaw, duration, t)
        elif cmd == wire.HL_STOP and self.source == "high":  # a stream is not the planner's
            self.source, self.segment = "off", None
        return []

    def _localization(self, channel, payload, t):
        if channel == wire.LOC_CH_POSITION and len(payload) >= 12:
            self.external_position(np.array(struct.unpack_from("<fff", payload)), t)
        elif channel == wire.LOC_CH_GENERIC:
            kind = payload[0]
            if kind == wire.LOC_EXT_POSE and len(payload) >= 29:
                values = struct.unpack_from("<fffffff", payload, 1)
                self.external_position(np.array(values[:3]), t)
            elif kind == wire.LOC_EMERGENCY_STOP:
                self._emergency_stop()
            elif kind == wire.LOC_EMERGENCY_STOP_WATCHDOG:
                self.estop_deadline = t + ESTOP_WATCHDOG_S
        return []

    def external_position(self, position: np.ndarray, t: float) -> None:
        """A position measurement (m, world) at t (s): what extpos / extpose carry."""
        r = float(self.params["locSrv.extPosStdDev"]) ** 2
        self.variance = self.variance * r / (self.variance + r)  # scalar Kalman update
        self.last_extpos, self.last_extpos_t = position, t

    def _emergency_stop(self) -> None:
        self.locked, self.source, self.segment = True, "off", None

    def _supervisor(self, channel, payload, t):
        cmd = payload[0]
        if channel == wire.SUP_CH_INFO and cmd == wire.SUP_GET_STATE_BITFIELD:
            body = bytes([cmd | 0x80]) + self.supervisor_bits().to_bytes(2, "little")
            return [wire.packet(wire.PORT_SUPERVISOR, channel, body)]
        if channel == wire.SUP_CH_COMMAND and cmd == wire.SUP_ARM and len(payload) >= 2:
            self._request_arming(bool(payload[1]), t)
            body = bytes([cmd | 0x80, int(not self.locked), int(self.armed)])
            return [wire.packet(wire.PORT_SUPERVISOR, channel, body)]
        if channel == wire.SUP_CH_COMMAND and cmd == wire.SUP_EMERGENCY_STOP:
            self._emergency_stop()
        if channel == wire.SUP_CH_COMMAND and cmd == wire.SUP_RECOVER:
            return [wire.packet(wire.PORT_SUPERVISOR, channel, bytes([cmd | 0x80, 0, 0]))]
        return []
