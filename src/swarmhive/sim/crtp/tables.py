"""The log and parameter tables one simulated Crazyflie exposes, and its log blocks.

Names, types and defaults are the firmware's (crazyflie-firmware `src/modules/src/*.c`,
`LOG_GROUP_START` / `PARAM_GROUP_START` blocks) for the variables a ground station uses:
the state estimate, the battery, the Kalman variances (cflib's "wait for the estimator"
example reads kalman.varPX/varPY/varPZ) and the estimator / commander switches.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from swarmhive.sim.crtp import wire
from swarmhive.sim.crtp.wire import TocEntry

LOG_TOC: list[TocEntry] = [
    *(TocEntry("stateEstimate", n, "float") for n in ("x", "y", "z", "vx", "vy", "vz")),
    *(TocEntry("stateEstimate", n, "float") for n in ("roll", "pitch", "yaw")),  # degrees
    *(TocEntry("stateEstimate", n, "float") for n in ("qx", "qy", "qz", "qw")),
    TocEntry("pm", "vbat", "float"),  # V
    TocEntry("pm", "state", "int8_t"),  # 0 battery, 1 charging, 2 charged, 3 low power
    TocEntry("pm", "batteryLevel", "uint8_t"),  # percent
    *(TocEntry("kalman", n, "float") for n in ("varPX", "varPY", "varPZ")),  # m^2
    TocEntry("supervisor", "info", "uint16_t"),  # the supervisor bitfield
    TocEntry("sys", "armed", "uint8_t"),
]

# (entry, default value)
PARAM_TOC: list[tuple[TocEntry, float]] = [
    (TocEntry("stabilizer", "estimator", "uint8_t"), 2),  # 1 complementary, 2 Kalman
    (TocEntry("stabilizer", "controller", "uint8_t"), 1),  # 1 PID, 2 Mellinger, ...
    (TocEntry("stabilizer", "stop"  , "uint8_t"), 0),  # non-zero: motors off (emergency)
    (TocEntry("kalman", "resetEstimation", "uint8_t"), 0),
    (TocEntry("commander", "enHighLevel", "uint8_t"), 1),
    (TocEntry("locSrv", "extPosStdDev", "float"), 0.01),  # m, extpos measurement noise
    (TocEntry("locSrv", "extQuatStdDev", "float"), 4.5e-3),  # rad, extpose attitude noise
    (TocEntry("pm", "lowVoltage", "float"), 3.2),  # V, PM_BAT_LOW_VOLTAGE
    (TocEntry("pm", "criticalLowVoltage", "float"), 3.0),  # V, PM_BAT_CRITICAL_LOW_VOLTAGE
    (TocEntry("firmware", "revision0", "uint32_t", read_only=True), 0x5157A5),
    (TocEntry("firmware", "modified", "uint8_t", read_only=True), 0),
    (TocEntry("deck", "bcLighthouse4", "uint8_t", read_only=True), 0),
]

LOG_ITEMS = [wire.log_toc_item(e) for e in LOG_TOC]
PARAM_ITEMS = [wire.param_toc_item(e) for e, _ in PARAM_TOC]
LOG_CRC = wire.toc_crc(LOG_ITEMS)
PARAM_CRC = wire.toc_crc(PARAM_ITEMS)


def toc_reply(port: int, payload: bytes, items: list[bytes], crc: int) -> bytes | None:
    """Answer a TOC request (v1 or v2) on `port`, channel 0; None for an unknown one."""
    cmd = payload[0]
    n = len(items)
    if cmd == wire.TOC_CMD_INFO_V2:
        # count, CRC, then the firmware's max blocks / max ops (read only by older clients)
        body = struct.pack("<BHIBB", cmd, n, crc, wire.LOG_MAX_BLOCKS, 128)
    elif cmd == wire.TOC_CMD_INFO_V1:
        body = struct.pack("<BBIBB", cmd, n, crc, wire.LOG_MAX_BLOCKS, 128)
    elif cmd == wire.TOC_CMD_ITEM_V2 and len(payload) >= 3:
        index = payload[1] | payload[2] << 8
        if index >= n:
            return None
        body = struct.pack("<BH", cmd, index) + items[index]
    elif cmd == wire.TOC_CMD_ITEM_V1 and len(payload) >= 2:
        index = payload[1]
        if index >= n:
            return None
        body = struct.pack("<BB", cmd, index) + items[index]
    else:
        return None
    return wire.packet(port, 0, body)


@dataclass
class LogBlock:
    """A log block the client created: variables (TOC index, fetch type id) and a period."""

    block_id: int
    variables: list[tuple[int, int]] = field(default_factory=list)
    period_s: float = 0.1
    started: bool = False
    next_due_s: float = 0.0

    def payload_size(self) -> int:
        return sum(struct.calcsize(wire.LOG_CODE_BY_ID[fetch]) for _, fetch in self.variables)


class LogService:
    """The log port: block settings on channel 1, periodic data on channel 2."""

    def __init__(self):
        self.blocks: dict[int, LogBlock] = {}

    def handle_settings(self, payload: bytes, t: float) -> list[bytes]:
        cmd = payload[0]
        block_id = payload[1] if len(payload) > 1 else 0
        status = 0
        if cmd == wire.LOG_RESET:
            self.blocks.clear()
        elif cmd in (wire.LOG_CREATE, wire.LOG_CREATE_V2, wire.LOG_APPEND, wire.LOG_APPEND_V2):
            status = self._add_variables(cmd, block_id, payload[2:])
        elif cmd == wire.LOG_START:
            block = self.blocks.get(block_id)
            if block is None:
                status = 2  # ENOENT
            else:
                # period byte is in units of 10 ms (log.c)
                block.period_s = max(payload[2], 1) * 0.01 if len(payload) > 2 else 0.1
                block.started, block.next_due_s = True, t
        elif cmd == wire.LOG_STOP:
            if block_id in self.blocks:
                self.blocks[block_id].started = False
            else:
                status = 2
        elif cmd == wire.LOG_DELETE:
            status = 0 if self.blocks.pop(block_id, None) is not None else 2
        else:
            status = 8  # ENOEXEC
        return [wire.packet(wire.PORT_LOG, wire.LOG_CH_SETTINGS, bytes([cmd, block_id, status]))]

    def _add_variables(self, cmd: int, block_id: int, spec: bytes) -> int:
        creating = cmd in (wire.LOG_CREATE, wire.LOG_CREATE_V2)
        v2 = cmd in (wire.LOG_CREATE_V2, wire.LOG_APPEND_V2)
        if creating:
            if block_id in self.blocks:
                return 17  # EEXIST
            if len(self.blocks) >= wire.LOG_MAX_BLOCKS:
                return 12  # ENOMEM
            self.blocks[block_id] = LogBlock(block_id)
        block = self.blocks.get(block_id)
        if block is None:
            return 2
        step = 3 if v2 else 2
        added = []
        for k in range(0, len(spec) - step + 1, step):
            fetch = spec[k] & 0x0F
            index = spec[k + 1] | (spec[k + 2] << 8 if v2 else 0)
            if index >= len(LOG_TOC) or fetch not in wire.LOG_CODE_BY_ID:
                return 2  # raw memory addresses and unknown variables are not supported
            added.append((index, fetch))
        block.variables.extend(added)
        if block.payload_size() > 26:  # 30 bytes less id and 3-byte timestamp
            del block.variables[-len(added):]
            return 7  # E2BIG
        return 0

    def due_packets(self, t: float, values: dict[str, float]) -> list[bytes]:
        """Data packets for every started block whose period has elapsed at time t (s)."""
        out = []
        timestamp_ms = int(t * 1000) & 0xFFFFFF
        for block in self.blocks.values():
            if not block.started or t + 1e-9 < block.next_due_s:
                continue
            block.next_due_s = max(block.next_due_s + block.period_s, t)
            body = bytearray([block.block_id]) + timestamp_ms.to_bytes(3, "little")
            for index, fetch in block.variables:
                code = wire.LOG_CODE_BY_ID[fetch]
                value = values[LOG_TOC[index].full_name]
                if code[-1] in "fe":
                    body += struct.pack(code, float(value))
                else:
                    body += struct.pack(code, int(value))
            out.append(wire.packet(wire.PORT_LOG, wire.LOG_CH_DATA, bytes(body)))
        return out
