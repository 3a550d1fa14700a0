"""The flight log's topics and the JSON schemas of its swarmhive.* messages.

Every channel of a flight log (and of the live view, which serves the same channels) carries
either a Foxglove well-known schema (foxglove.messages) or one of the JSON schemas below;
`JSON_SCHEMAS` lists them all by title, and docs/viewing-flights.md lists every topic.
"""

from __future__ import annotations

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_NUMBER = {"type": "number"}

DETECTION_SCHEMA = {
    "title": "swarmhive.TagDetection", "type": "object",
    "properties": {
        "t_capture": _NUMBER, "t_arrival": _NUMBER, "latency_s": _NUMBER,
        "tag_id": {"type": "integer"}, "predicted": {"type": "boolean"},
        "accepted": {"type": "boolean"},  # the ground station made a measurement of it
        "position_m": _VEC3,  # tag centre in the OpenCV camera frame
        "rotation": {"type": "array", "items": _VEC3},  # tag -> camera, rows of the 3x3 matrix
        # derived, world frame; null where the detection was rejected
        "platform_position": {"anyOf": [_VEC3, {"type": "null"}]},
        "platform_yaw": {"type": ["number", "null"]},
    },
}
SETPOINTS_SCHEMA = {
    "title": "swarmhive.Setpoints", "type": "object",
    "properties": {"t": _NUMBER, "drones": {"type": "array", "items": {
        "type": "object",
        "properties": {"name": {"type": "string"}, "mode": {"type": "integer"},
                       "position": _VEC3, "velocity": _VEC3, "acceleration": _VEC3,
                       "yaw": _NUMBER},
    }}},
}
PHASE_SCHEMA = {
    "title": "swarmhive.PhaseChange", "type": "object",
    "properties": {"t": _NUMBER, "phase": {"type": "string"}, "reason": {"type": "string"}},
}
ESTIMATE_SCHEMA = {
    "title": "swarmhive.PlatformEstimate", "type": "object",
    "properties": {"t": _NUMBER, "position": _VEC3, "velocity": _VEC3, "yaw": _NUMBER},
}

CONFIG_TOPIC = "/mission/config"
OBSERVATIONS_TOPIC = "/ground_station/observations"
SETPOINTS_TOPIC = "/setpoints"
PHASE_TOPIC = "/mission/phase"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
CALIBRATION_TOPIC = "/camera/calibration"
IMAGE_TOPIC = "/camera/image"
ANNOTATIONS_TOPIC = "/camera/annotations"
SLOT_ERROR_TOPIC = "/mission/slot_error"
TELEMETRY_TOPIC = "/hardware/telemetry"
SAFETY_TOPIC = "/hardware/safety"
CAMERA_CLOCK_TOPIC = "/camera/clock"
ONBOARD_FRAME_SUFFIX = "_onboard"  # /tf: world -> <drone name>_onboard, the drone's estimate
LOG_FORMAT = 1  # version of the /mission/config and /ground_station/observations layout

_ROWS = {"type": "array", "items": {"type": "array", "items": {"type": ["number", "null"]}}}
_FLAGS = {"type": "array", "items": {"type": "boolean"}}
CONFIG_SCHEMA = {
    "title": "swarmhive.MissionConfig", "type": "object",
    "properties": {"t": _NUMBER, "format": {"type": "integer"}, "method": {"type": "string"},
                   "drone_names": {"type": "array", "items": {"type": "string"}},
                   "scenario_yaml": {"type": "string"}},
}
OBSERVATIONS_SCHEMA = {
    "title": "swarmhive.Observations", "type": "object",
    "properties": {
        "t": _NUMBER,
        "mocap": {"type": "array", "items": {"type": "object", "properties": {
            "t_capture": _NUMBER, "positions": _ROWS, "quaternions": _ROWS, "valid": _FLAGS}}},
        "detections": {"type": "array", "items": {"type": "object", "properties": {
            "t_capture": _NUMBER, "t_arrival": _NUMBER, "tag_id": {"type": "integer"},
            "position_m": _VEC3, "rotation": {"type": "array", "items": _VEC3},
            "corners_px": _ROWS, "predicted": {"type": "boolean"},
            "decision_margin": _NUMBER}}},
        "link_ok": {"type": ["array", "null"], "items": {"type": "boolean"}},
    },
}

_OPTIONAL_NUMBERS = {"type": "array", "items": {"type": ["number", "null"]}}
_NAMES = {"type": "array", "items": {"type": "string"}}
SLOT_ERROR_SCHEMA = {
    "title": "swarmhive.SlotError", "type": "object",
    "properties": {
        "t": _NUMBER, "drone_names": _NAMES,
        # horizontal distance of each drone from its slot on the pad, m; null where unknown
        "error_m": _OPTIONAL_NUMBERS,
        # the pad pose the slots are placed with: "truth" (simulator) or "estimate"
        "reference": {"type": "string", "enum": ["truth", "estimate"]},
    },
}
# Per drone, in drone_names' order; null where unknown (before the first log, or a statistic
# the link does not report).
TELEMETRY_SCHEMA = {
    "title": "swarmhive.Telemetry", "type": "object",
    "properties": {
        "t": _NUMBER, "drone_names": _NAMES,
        "battery_v": _OPTIONAL_NUMBERS,  # pm.vbat, V
        "onboard_position": _ROWS,  # stateEstimate.x/y/z, m, world frame
        "onboard_quaternion": _ROWS,  # stateEstimate.qx/qy/qz/qw
        "link_ok": _FLAGS,  # heard within the safety limits' link timeout
        "seconds_since_heard": _OPTIONAL_NUMBERS,  # since its last log packet
        "log_rate_hz": _OPTIONAL_NUMBERS,  # state log packets received per second
        "link_drops": {"type": "array", "items": {"type": "integer"}},  # this flight
        # cflib's link statistics: p95 echo round trip (any link); on a Crazyradio only,
        # acknowledged share, uplink RSSI and packet rates
        "latency_ms": _OPTIONAL_NUMBERS, "link_quality_pct": _OPTIONAL_NUMBERS,
        "uplink_rssi_dbm": _OPTIONAL_NUMBERS, "uplink_rate_hz": _OPTIONAL_NUMBERS,
        "downlink_rate_hz": _OPTIONAL_NUMBERS,
        "safety_state": {"type": "string", "enum": ["nominal", "landing", "cut"]},
    },
}
SAFETY_EVENT_SCHEMA = {
    "title": "swarmhive.SafetyEvent", "type": "object",
    "properties": {"t": _NUMBER, "reason": {"type": "string"}},
}
# The leader camera node's clock against the ground station's (hardware.clock_sync):
# node minus ground, s; the true offset lies within uncertainty_s of offset_s.
CAMERA_CLOCK_SCHEMA = {
    "title": "swarmhive.CameraClock", "type": "object",
    "properties": {"t": _NUMBER, "offset_s": _NUMBER, "uncertainty_s": _NUMBER,
                   "round_trip_s": _NUMBER, "exchanges": {"type": "integer"}},
}

JSON_SCHEMAS = {schema["title"]: schema for schema in (
    DETECTION_SCHEMA, SETPOINTS_SCHEMA, PHASE_SCHEMA, ESTIMATE_SCHEMA, CONFIG_SCHEMA,
    OBSERVATIONS_SCHEMA, SLOT_ERROR_SCHEMA, TELEMETRY_SCHEMA, SAFETY_EVENT_SCHEMA,
    CAMERA_CLOCK_SCHEMA)}
