"""CRTP numbers and encodings, as the Crazyflie firmware and cflib use them.

Sources: crazyflie-firmware `src/modules/src/crtp_*.c`, `log.c`, `param_logic.c`, `supervisor.c`,
`crtp_localization_service.c`, `quatcompress.h`; cflib `crtp/crtpstack.py`, `crazyflie/*.py`.
Every multi-byte field is little-endian.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

# --- ports (crtp.h) ------------------------------------------------------------------------------
PORT_CONSOLE = 0x0
PORT_PARAM = 0x2
PORT_COMMANDER = 0x3
PORT_MEM = 0x4
PORT_LOG = 0x5
PORT_LOCALIZATION = 0x6
PORT_COMMANDER_GENERIC = 0x7
PORT_SETPOINT_HL = 0x8
PORT_SUPERVISOR = 0x9
PORT_PLATFORM = 0xD
PORT_LINK = 0xF

# The CRTP protocol version we report. 12 is the first with the supervisor port (arming,
# emergency stop), so cflib takes its current code paths (go_to_2, supervisor arming).
PROTOCOL_VERSION = 12
FIRMWARE_MAGIC = b"Bitcraze Crazyflie"  # the link-service "source" reply cflib looks for

# --- table-of-contents commands (shared by the log and param ports, channel 0) -----------------
TOC_CMD_ITEM_V1 = 0
TOC_CMD_INFO_V1 = 1
TOC_CMD_ITEM_V2 = 2
TOC_CMD_INFO_V2 = 3

# --- log port (log.c) -----------------------------------------------------------------------------
LOG_CH_TOC, LOG_CH_SETTINGS, LOG_CH_DATA = 0, 1, 2
LOG_CREATE, LOG_APPEND, LOG_DELETE, LOG_START, LOG_STOP, LOG_RESET = 0, 1, 2, 3, 4, 5
LOG_CREATE_V2, LOG_APPEND_V2 = 6, 7
LOG_MAX_BLOCKS = 16  # firmware LOG_MAX_BLOCKS
# Log type ids and their struct codes (log.h)
LOG_TYPES = {"uint8_t": (0x01, "<B"), "uint16_t": (0x02, "<H"), "uint32_t": (0x03, "<L"),
             "int8_t": (0x04, "<b"), "int16_t": (0x05, "<h"), "int32_t": (0x06, "<i"),
             "float": (0x07, "<f"), "FP16": (0x08, "<e")}
LOG_CODE_BY_ID = {type_id: code for type_id, code in LOG_TYPES.values()}

# --- param port (param_logic.c) -------------------------------------------------------------------
PARAM_CH_TOC, PARAM_CH_READ, PARAM_CH_WRITE, PARAM_CH_MISC = 0, 1, 2, 3
PARAM_MISC_SET_BY_NAME = 0
PARAM_MISC_GET_EXTENDED_TYPE_V2 = 7
PARAM_MISC_GET_DEFAULT_V2 = 8
PARAM_TYPES = {"uint8_t": (0x08, "<B"), "uint16_t": (0x09, "<H"), "uint32_t": (0x0A, "<L"),
               "int8_t": (0x00, "<b"), "int16_t": (0x01, "<h"), "int32_t": (0x02, "<i"),
               "float": (0x06, "<f")}
PARAM_CODE_BY_ID = {type_id: code for type_id, code in PARAM_TYPES.values()}
PARAM_READ_ONLY = 0x40

# --- memory port: we report no memories (no EEPROM, decks or trajectories in the sim) ----------
MEM_CH_INFO = 0
MEM_CMD_INFO_NBR = 1

# --- commanders ---------------------------------------------------------------------------------
GENERIC_CH_SETPOINT, GENERIC_CH_META = 0, 1
# generic setpoint types (crtp_commander_generic.c, enum packet_type)
SETPOINT_STOP, SETPOINT_LEGACY_VELOCITY_WORLD, SETPOINT_LEGACY_ZDISTANCE = 0, 1, 2
SETPOINT_CPPM_EMU, SETPOINT_ALT_HOLD, SETPOINT_LEGACY_HOVER = 3, 4, 5
SETPOINT_FULL_STATE, SETPOINT_POSITION, SETPOINT_VELOCITY_WORLD = 6, 7, 8
SETPOINT_ZDISTANCE, SETPOINT_HOVER, SETPOINT_MANUAL = 9, 10, 11
META_NOTIFY_SETPOINT_STOP = 0
HL_SET_GROUP_MASK, HL_STOP, HL_GO_TO, HL_TAKEOFF_2, HL_LAND_2, HL_GO_TO_2 = 0, 3, 4, 7, 8, 12

# --- localization (crtp_localization_service.c) ---------------------------------------------------
LOC_CH_POSITION, LOC_CH_GENERIC = 0, 1
LOC_EMERGENCY_STOP = 3
LOC_EMERGENCY_STOP_WATCHDOG = 4
LOC_EXT_POSE = 8

# --- supervisor (supervisor.c) ------------------------------------------------------------------
SUP_CH_INFO, SUP_CH_COMMAND = 0, 1
SUP_GET_STATE_BITFIELD = 0x0C
SUP_ARM, SUP_RECOVER, SUP_EMERGENCY_STOP = 0x01, 0x02, 0x03
SUP_BIT_CAN_BE_ARMED, SUP_BIT_IS_ARMED, SUP_BIT_CAN_FLY, SUP_BIT_IS_FLYING = 0, 1, 3, 4
SUP_BIT_AUTO_ARMED, SUP_BIT_IS_LOCKED = 2, 6

# --- link port ------------------------------------------------------------------------------------
LINK_CH_ECHO, LINK_CH_SOURCE = 0, 1
NULL_HEADER = 0xFF  # cflib's scan probe; the firmware's null packet is 0xF3


def header(port: int, channel: int) -> int:
    """CRTP header byte: port in the high nibble, the two link bits set, channel in bits 0-1."""
    return ((port & 0x0F) << 4) | (3 << 2) | (channel & 0x03)


def split_header(byte: int) -> tuple[int, int]:
    return (byte >> 4) & 0x0F, byte & 0x03


def packet(port: int, channel: int, payload: bytes) -> bytes:
    assert len(payload) <= 30, "CRTP payload is at most 30 bytes"
    return bytes([header(port, channel)]) + payload


@dataclass(frozen=True)
class TocEntry:
    """One variable of a log or param table: `group.name` of C type `ctype`."""

    group: str
    name: str
    ctype: str
    read_only: bool = False

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"


def log_toc_item(entry: TocEntry) -> bytes:
    type_id = LOG_TYPES[entry.ctype][0]
    return bytes([type_id]) + entry.group.encode() + b"\0" + entry.name.encode() + b"\0"


def param_toc_item(entry: TocEntry) -> bytes:
    type_id = PARAM_TYPES[entry.ctype][0] | (PARAM_READ_ONLY if entry.read_only else 0)
    return bytes([type_id]) + entry.group.encode() + b"\0" + entry.name.encode() + b"\0"


def toc_crc(items: list[bytes]) -> int:
    """A CRC over the whole table: cflib uses it only as its TOC-cache key, so any function of
    the table's content that changes when the table does is correct."""
    return zlib.crc32(b"".join(items)) & 0xFFFFFFFF


def decompress_quaternion(comp: int) -> tuple[float, float, float, float]:
    """Inverse of quatcompress.h: 2 bits index of the largest component, then three 10-bit
    fields (sign bit + 9-bit magnitude scaled by 1/sqrt(2)). Returns (x, y, z, w)."""
    mask = (1 << 9) - 1
    i_largest = comp >> 30
    q = [0.0, 0.0, 0.0, 0.0]
    sum_squares = 0.0
    for i in range(3, -1, -1):
        if i != i_largest:
            magnitude = (comp & mask) / mask / math.sqrt(2.0)
            negative = (comp >> 9) & 0x1
            comp >>= 10
            q[i] = -magnitude if negative else magnitude
            sum_squares += q[i] * q[i]
    q[i_largest] = math.sqrt(max(0.0, 1.0 - sum_squares))
    return q[0], q[1], q[2], q[3]


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad) of a quaternion, ZYX convention."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def unpack(fmt: str, payload: bytes, offset: int = 0):
    return struct.unpack_from(fmt, payload, offset)
