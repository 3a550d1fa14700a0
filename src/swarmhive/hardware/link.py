"""One Crazyflie over cflib: connect, log its state, send it poses and setpoints, land, stop.

The same code serves `radio://` (a Crazyradio to a real drone) and `udp://` (the simulator's
CRTP endpoint, swarmhive.sim.crtp). Units SI and radians everywhere except at the cflib calls
that take degrees (`send_position_setpoint`'s yaw), converted here and only here.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np

from swarmhive.hardware.swarm_file import CrazyflieEntry

logger = logging.getLogger(__name__)

ESTIMATOR_KALMAN = 2  # stabilizer.estimator value of the extended Kalman filter
LOG_PERIOD_MS = 100  # state and battery log: also the link's heartbeat
# cflib's examples/autonomy "wait for position estimator": 10 samples within 1e-3 m^2
VARIANCE_WINDOW = 10
VARIANCE_SPREAD_M2 = 1e-3
SUPERVISOR_CAN_BE_ARMED, SUPERVISOR_IS_ARMED, SUPERVISOR_IS_LOCKED = 0x1, 0x2, 0x40
REARM_PERIOD_S = 0.5  # a drone that logs itself disarmed while we fly it is asked again
PARAM_CONFIRM_S = 2.0  # a parameter write the firmware has not echoed by then failed



def default_toc_cache() -> str | None:
    """The folder cflib keeps the drones' log and parameter tables in (keyed by the tables' CRC,
    so a firmware update is never served stale tables): `$SWARMHIVE_TOC_CACHE`, else
    `$XDG_CACHE_HOME/swarmhive/cflib-toc` (`~/.cache/...`). Without it every connection
    downloads the full tables, seconds per drone. None when it cannot be made."""
    folder = os.environ.get("SWARMHIVE_TOC_CACHE") or str(
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "swarmhive"
        / "cflib-toc")
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder

class LinkError(RuntimeError):
    """A Crazyflie could not be reached or set up (one line naming it)."""


class CrazyflieLink:
    """The ground station's handle on one drone. `clock` is the backend's clock (s)."""

    def __init__(self, entry: CrazyflieEntry, clock: Callable[[], float],
                 rw_cache: str | None = None):
        from cflib.crazyflie import Crazyflie
        from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

        self.entry, self.clock = entry, clock
        self.cf = Crazyflie(rw_cache=rw_cache)
        self.scf = SyncCrazyflie(entry.uri, cf=self.cf)
        self.connected = False
        self.lost = False
        self.last_log_t: float | None = None
        self.position = np.full(3, np.nan)  # onboard estimate, m
        self.quaternion = np.full(4, np.nan)  # onboard estimate, x, y, z, w
        self.state_logs = 0  # state log packets received: the downlink's own rate
        # cflib's link statistics (cf.link_statistics): the p95 round trip of its echo pings
        # (ms, any link) and, on a Crazyradio only, the share of packets acknowledged (%),
        # the uplink RSSI (dBm) and the packet rates (packets/s); nan until reported.
        self.link_stats = {"latency_ms": math.nan, "link_quality_pct": math.nan,
                           "uplink_rssi_dbm": math.nan, "uplink_rate_hz": math.nan,
                           "downlink_rate_hz": math.nan}
        self.vbat_v = math.nan
        self.vbat_low_since: float | None = None  # clock time it fell under voltage_critical
        self.vbat_min_v = math.nan  # lowest pm.vbat since the flight began (new_flight)
        self.variances: deque[np.ndarray] = deque(maxlen=VARIANCE_WINDOW)
        self.supervisor_info: int | None = None  # supervisor.info as last logged
        self.armed_sent = False  # an arming request sent since the motors last stopped
        self._arm_sent_t = -math.inf
        self.streaming = False  # low-level setpoints sent since the last hand-off
        self.landing_until: float | None = None
        self.motors_off = True
        self.cut = False  # emergency-stopped: locked until power-cycled
        self._lock = threading.Lock()

    # --- connection -----------------------------------------------------------------------------
    def open(self) -> None:
        """Open the link (TOCs fetched), switch to the Kalman estimator, start logging."""
        try:
            self.scf.open_link()
        except Exception as err:
            raise LinkError(f"{self.entry.name} ({self.entry.uri}): cannot connect: "
                            f"{str(err).splitlines()[0] if str(err) else type(err).__name__}"
                            ) from None
        self.connected = True
        self.cf.connection_lost.add_callback(self._on_lost)
        self.cf.disconnected.add_callback(self._on_lost)
        statistics = self.cf.link_statistics
        for caller, key in ((statistics.latency_updated, "latency_ms"),
                            (statistics.link_quality_updated, "link_quality_pct"),
                            (statistics.uplink_rssi_updated, "uplink_rssi_dbm"),
                            (statistics.uplink_rate_updated, "uplink_rate_hz"),
                            (statistics.downlink_rate_updated, "downlink_rate_hz")):
            caller.add_callback(lambda value, key=key: self._on_link_stat(key, value))
        self.cf.param.set_value("stabilizer.estimator", str(ESTIMATOR_KALMAN))
        self.cf.param.set_value("commander.enHighLevel", "1")
        self._apply_firmware_params()
        self._start_logs()

    def _apply_firmware_params(self) -> None:
        """The swarm file's `firmware_params`, checked against this drone's parameter table
        before any is written (a name it lacks, a read-only one, a fraction for an integer:
        LinkError naming the key), then written and each confirmed by the firmware's echo."""
        from cflib.crazyflie.param import ParamTocElement

        params = self.entry.firmware_params
        where = f"{self.entry.name}: firmware_params"
        toc = self.cf.param.toc
        for name, value in params:
            element = toc.get_element_by_complete_name(name)
            if element is None:
                raise LinkError(f"{where}.{name}: no such parameter in this drone's firmware")
            if element.access == ParamTocElement.RO_ACCESS:
                raise LinkError(f"{where}.{name}: read-only in this drone's firmware")
            if element.pytype not in ("<f", "<d", "<e") and not float(value).is_integer():
                raise LinkError(f"{where}.{name}: must be an integer ({element.ctype}), "
                                f"got {value:g}")
        echoed = {name: threading.Event() for name, _ in params}
        for name, value in params:
            group, short = name.split(".", 1)
            self.cf.param.add_update_callback(
                group=group, name=short, cb=lambda complete, v, e=echoed[name]: e.set())
            self.cf.param.set_value(name, value)
        deadline = time.monotonic() + PARAM_CONFIRM_S
        for name, value in params:
            if not echoed[name].wait(max(0.0, deadline - time.monotonic())):
                raise LinkError(f"{where}.{name}: the firmware did not confirm the write")
            group, short = name.split(".", 1)
            kept = float(self.cf.param.values[group][short])
            if not math.isclose(kept, value, rel_tol=1e-6, abs_tol=1e-9):
                raise LinkError(f"{where}.{name}: the firmware kept {kept:g}, not {value:g}")
        if params:
            logger.info("%s: firmware_params set: %s", self.entry.name,
                        ", ".join(f"{n}={v:g}" for n, v in params))

    def read_param(self, name: str, timeout_s: float = 2.0) -> float:
        """One parameter read from the drone now (not cflib's cached copy), e.g. to check a
        firmware_params write reached it."""
        group, short = name.split(".", 1)
        answered = threading.Event()
        values: list[str] = []

        def on_value(complete: str, value: str) -> None:
            values.append(value)
            answered.set()

        self.cf.param.add_update_callback(group=group, name=short, cb=on_value)
        try:
            self.cf.param.request_param_update(name)
            if not answered.wait(timeout_s):
                raise LinkError(f"{self.entry.name}: no answer reading {name}")
        finally:
            self.cf.param.remove_update_callback(group=group, name=short, cb=on_value)
        return float(values[-1])

    def _start_logs(self) -> None:
        from cflib.crazyflie.log import LogConfig

        state = LogConfig(name="swarmhive_state", period_in_ms=LOG_PERIOD_MS)
        for name in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "pm.vbat"):
            state.add_variable(name, "float")
        kalman = LogConfig(name="swarmhive_kalman", period_in_ms=LOG_PERIOD_MS)
        for name in ("kalman.varPX", "kalman.varPY", "kalman.varPZ"):
            kalman.add_variable(name, "float")
        kalman.add_variable("supervisor.info", "uint16_t")
        # A log block holds 26 bytes: the attitude is a third one.
        attitude = LogConfig(name="swarmhive_attitude", period_in_ms=LOG_PERIOD_MS)
        for name in ("stateEstimate.qx", "stateEstimate.qy", "stateEstimate.qz",
                     "stateEstimate.qw"):
            attitude.add_variable(name, "float")
        for config, callback in ((state, self._on_state), (kalman, self._on_kalman),
                                 (attitude, self._on_attitude)):
            self.cf.log.add_config(config)
            config.data_received_cb.add_callback(callback)
            config.start()

    def _on_state(self, timestamp, data, config) -> None:
        with self._lock:
            self.position = np.array([data["stateEstimate.x"], data["stateEstimate.y"],
                                      data["stateEstimate.z"]])
            self.vbat_v = float(data["pm.vbat"])
            self.vbat_min_v = float(np.fmin(self.vbat_min_v, self.vbat_v))
            self.last_log_t = self.clock()
            self.state_logs += 1
            if not self.vbat_v < self.entry.voltage_critical_v:
                self.vbat_low_since = None
            elif self.vbat_low_since is None:
                self.vbat_low_since = self.last_log_t

    def _on_attitude(self, timestamp, data, config) -> None:
        with self._lock:
            self.quaternion = np.array([data["stateEstimate.qx"], data["stateEstimate.qy"],
                                        data["stateEstimate.qz"], data["stateEstimate.qw"]])

    def _on_link_stat(self, key: str, value) -> None:
        with self._lock:
            self.link_stats[key] = float(value)

    def onboard_state(self) -> tuple[np.ndarray, np.ndarray, float, dict[str, float], int]:
        """The newest onboard estimate (position m, quaternion x, y, z, w), pm.vbat (V), the
        link statistics and how many state logs arrived, read together."""
        with self._lock:
            return (self.position.copy(), self.quaternion.copy(), self.vbat_v,
                    dict(self.link_stats), self.state_logs)

    def battery_critical(self, t: float, hold_s: float) -> bool:
        """Under its critical voltage for `hold_s` without a break (a sag under a burst of
        thrust is brief; a flat battery stays low)."""
        with self._lock:
            return self.vbat_low_since is not None and t - self.vbat_low_since >= hold_s

    def _on_kalman(self, timestamp, data, config) -> None:
        with self._lock:
            self.variances.append(np.array([data["kalman.varPX"], data["kalman.varPY"],
                                            data["kalman.varPZ"]]))
            self.supervisor_info = int(data["supervisor.info"])
            self.last_log_t = self.clock()

    def _on_lost(self, uri, *message) -> None:
        if self.connected:
            logger.warning("link to %s lost: %s", self.entry.name, message[0] if message else "")
        self.lost = True

    def link_ok(self, now: float, timeout_s: float) -> bool:
        return (self.connected and not self.lost and self.last_log_t is not None
                and now - self.last_log_t <= timeout_s)

    # --- estimator ------------------------------------------------------------------------------
    def reset_estimator(self) -> None:
        self.cf.param.set_value("kalman.resetEstimation", "1")
        time.sleep(0.1)
        self.cf.param.set_value("kalman.resetEstimation", "0")
        with self._lock:
            self.variances.clear()

    def estimator_converged(self) -> bool:
        with self._lock:
            if len(self.variances) < VARIANCE_WINDOW:
                return False
            window = np.array(self.variances)
        return bool(np.all(window.max(axis=0) - window.min(axis=0) < VARIANCE_SPREAD_M2))

    # --- streaming ------------------------------------------------------------------------------
    def send_pose(self, position: np.ndarray, quaternion: np.ndarray | None) -> None:
        """Motion-capture pose to the onboard estimator (quaternion x, y, z, w)."""
        if not self._usable():
            return
        if quaternion is None:
            self.cf.extpos.send_extpos(*map(float, position))
        else:
            self.cf.extpos.send_extpose(*map(float, position), *map(float, quaternion))

    def new_flight(self) -> None:
        """Forget the last flight's per-flight state (the link stays open)."""
        with self._lock:
            self.vbat_min_v = self.vbat_v
        self.streaming, self.landing_until = False, None

    def arm(self) -> None:
        """Ask the supervisor to arm, once per flight; again while the drone logs itself
        disarmed (a supervisor that disarmed it after the last landing, or a request lost).
        An auto-arming Crazyflie 2.1 is armed already and answers yes."""
        if not self._usable():
            return
        now = self.clock()
        with self._lock:
            info = self.supervisor_info
        disarmed = info is not None and not info & SUPERVISOR_IS_ARMED
        if not self.armed_sent or (disarmed and now - self._arm_sent_t > REARM_PERIOD_S):
            self.cf.supervisor.send_arming_request(True)
            self.armed_sent, self._arm_sent_t = True, now

    @property
    def locked(self) -> bool:
        """The supervisor logs the drone locked (an emergency stop: power-cycle it)."""
        with self._lock:
            return self.supervisor_info is not None and bool(
                self.supervisor_info & SUPERVISOR_IS_LOCKED)

    def send_full_state(self, position, velocity, acceleration, yaw_rad: float) -> None:
        if not self._usable():
            return
        half = 0.5 * yaw_rad
        orientation = [0.0, 0.0, math.sin(half), math.cos(half)]
        self.cf.commander.send_full_state_setpoint(
            list(map(float, position)), list(map(float, velocity)),
            list(map(float, acceleration)), orientation, 0.0, 0.0, 0.0)
        self.streaming, self.motors_off = True, False

    def send_position(self, position, yaw_rad: float) -> None:
        if not self._usable():
            return
        x, y, z = map(float, position)
        self.cf.commander.send_position_setpoint(x, y, z, math.degrees(yaw_rad))  # cflib: deg
        self.streaming, self.motors_off = True, False

    def stop_motors(self) -> None:
        """Motors off now (the drone falls if airborne): the stop setpoint and HL stop."""
        if self._usable():
            self.cf.commander.send_stop_setpoint()
            self.cf.high_level_commander.stop()
        self.streaming, self.landing_until, self.motors_off = False, None, True
        self.armed_sent = False  # the supervisor disarms a landed drone: ask again next time

    def emergency_stop(self) -> None:
        """Motors off and the drone locked until it is power-cycled (sent once)."""
        if self._usable() and not self.cut:
            self.cf.commander.send_stop_setpoint()
            self.cf.supervisor.send_emergency_stop()
            self.cut = True
        self.streaming, self.landing_until, self.motors_off = False, None, True

    def begin_landing(self, now: float, ground_z_m: float, speed_mps: float) -> None:
        """Hand control to the onboard high-level commander and land at `speed_mps`."""
        if not self._usable():
            return
        with self._lock:
            z = float(self.position[2]) if np.isfinite(self.position[2]) else 1.0
        duration = max(1.0, (z - ground_z_m) / speed_mps)
        # notify_setpoint_stop: the low-level stream ends, the high-level commander takes
        # over from the current setpoint instead of the commander watchdog timing out.
        self.cf.commander.send_notify_setpoint_stop()
        self.cf.high_level_commander.land(ground_z_m, duration)
        self.streaming, self.landing_until = False, now + duration + 0.5

    def takeoff(self, height_m: float, duration_s: float, yaw_rad: float | None = None
                ) -> None:
        """High-level takeoff to `height_m` (absolute, m) over `duration_s`, turning to
        `yaw_rad` (None: keeping its yaw). After a streamed
        setpoint (a mission's, or the stop setpoint that ended it) the firmware ignores the
        high-level commander until notify_setpoint_stop relaxes the priority: sent first."""
        if self._usable():
            self.arm()
            self.cf.commander.send_notify_setpoint_stop()
            self.cf.high_level_commander.takeoff(height_m, duration_s, yaw=yaw_rad)
            self.motors_off = False

    def go_to(self, position, yaw_rad: float, duration_s: float) -> None:
        """High-level go-to `position` (absolute, m) with `yaw_rad` over `duration_s`."""
        if self._usable():
            x, y, z = map(float, position)
            self.cf.high_level_commander.go_to(x, y, z, yaw_rad, duration_s)

    def land(self, ground_z_m: float, duration_s: float) -> None:
        """High-level landing to `ground_z_m` (absolute, m) over `duration_s`."""
        if self._usable():
            self.cf.high_level_commander.land(ground_z_m, duration_s)

    def _usable(self) -> bool:
        return self.connected and not self.lost and self.cf.link is not None

    def close(self) -> None:
        if self.connected:
            self.connected = False  # before close_link, whose 'disconnected' is not a loss
            try:
                # cflib's latency ping thread, left running, can send on the socket close_link
                # has just closed; the link error it raises then stops the statistics from
                # inside that thread, which cannot join itself (a traceback on the terminal).
                self.scf.cf.link_statistics.stop()
                self.scf.close_link()
            except Exception as err:  # closing a dead link must not mask what killed it
                logger.info("closing %s: %s", self.entry.name, err)
