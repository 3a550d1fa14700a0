"""The lab's swarm file, in the style of crazyswarm2's `crazyflies.yaml`.

    robots:
      leader:                       # the drone's name; also its rigid body unless `rigid_body`
        enabled: true
        uri: radio://0/80/2M/E7E7E7E701
        initial_position: [0.0, 0.0, 0.0]   # m, world frame (z up)
        type: leader_quad           # key into robot_types
        role: leader                # swarmhive: leader | follower
      cf2: {uri: radio://0/80/2M/E7E7E7E702, initial_position: [0.3, 0.3, 0], type: cf21,
            role: follower}
    robot_types:
      cf21:
        vehicle: crazyflie21        # swarmhive: key into the scenario's vehicles
        battery: {voltage_warning: 3.8, voltage_critical: 3.7}   # V, per cell as crazyswarm2

    all:
      firmware_params:              # crazyswarm2's: set over cflib at connect, on every drone
        stabilizer: {controller: 2} # group: {name: value}; robot_types.T and robots.R may
                                    # carry their own (robot over type over all)
    safety:                         # swarmhive: SafetyLimits fields (hardware.safety), optional
      fence_min_m: [-2.5, -2.5, -0.1]
      fence_max_m: [2.5, 2.5, 2.0]
      breach_action: land
    platform:                       # swarmhive, optional: the robot's rigid body, for scoring
      rigid_body: robot             # its name in motion capture
      pad_offset_m: [0.0, 0.0, 0.70]  # the pad centre on its surface, in the body's frame
      yaw_offset_rad: 0.0           # the pad's +x (the robot's forward) from the body's +x

`platform` is read only by the lab's scorer (hardware.platform_scoring): landing errors in
the platform frame, as in simulation. The ground station never sees it: its motion capture
holds the drones' rigid bodies only, whether or not the platform is declared.

`radio://` and `udp://` URIs are flown by the same code. Errors are `SwarmFileError`, one line
naming the robot and the field. Of crazyswarm2's `all:` section only `firmware_params` is
read (its logging and broadcast settings are the ROS driver's business). A parameter the
drone's firmware lacks is refused when the link opens, before anything flies
(`hardware.link.CrazyflieLink`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from swarmhive.hardware.safety import SafetyLimits

URI_SCHEMES = ("radio://", "udp://", "usb://", "tcp://")


class SwarmFileError(ValueError):
    """The swarm file is invalid; `str(err)` is one line naming the file, robot and field."""


@dataclass(frozen=True)
class CrazyflieEntry:
    name: str
    role: str  # "leader" | "follower"
    uri: str
    vehicle: str  # key into Scenario.vehicles
    initial_position: tuple[float, float, float]  # m, world frame
    rigid_body: str  # the motion-capture rigid body's name
    voltage_warning_v: float = 3.8  # V, crazyswarm2's default
    voltage_critical_v: float = 3.7  # V, crazyswarm2's default
    # ("group.name", value) written over cflib's param API at connect, in this order
    firmware_params: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class PlatformBody:
    """The ground robot's motion-capture rigid body and where its pad is on it."""

    rigid_body: str
    pad_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # pad centre, body frame
    yaw_offset_rad: float = 0.0  # the pad's +x from the body's +x, about z


@dataclass(frozen=True)
class SwarmFile:
    drones: list[CrazyflieEntry]
    safety: SafetyLimits = field(default_factory=SafetyLimits)
    platform: PlatformBody | None = None  # tracked for scoring only; None: not tracked

    @property
    def names(self) -> list[str]:
        return [d.name for d in self.drones]

    @property
    def uris(self) -> list[str]:
        return [d.uri for d in self.drones]


def _fail(where: str, message: str) -> SwarmFileError:
    return SwarmFileError(f"{where}: {message}")


def _float3(value: Any, where: str) -> tuple[float, float, float]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise _fail(where, f"must be three numbers [x, y, z], got {value!r}") from None
    if len(out) != 3:
        raise _fail(where, f"must be three numbers [x, y, z], got {len(out)}")
    return out[0], out[1], out[2]


def parse_swarm(document: Any, source: str = "swarm file") -> SwarmFile:
    """Build a `SwarmFile` from the parsed YAML `document`; `source` names it in errors."""
    if not isinstance(document, dict) or not isinstance(document.get("robots"), dict):
        raise _fail(source, "needs a 'robots:' mapping of drone name to its settings")
    types = document.get("robot_types") or {}
    if not isinstance(types, dict):
        raise _fail(source, "'robot_types' must be a mapping")
    common = document.get("all") or {}
    if not isinstance(common, dict):
        raise _fail(f"{source}: all", "must be a mapping")
    common_params = _parse_firmware_params(common.get("firmware_params"),
                                           f"{source}: all.firmware_params")
    drones = []
    for name, robot in document["robots"].items():
        where = f"{source}: robots.{name}"
        if not isinstance(robot, dict):
            raise _fail(where, "must be a mapping")
        if not robot.get("enabled", True):
            continue
        unknown = set(robot) - {"enabled", "uri", "initial_position", "type", "role",
                                "rigid_body", "vehicle", "firmware_params"}
        if unknown:
            raise _fail(where, f"unknown key {sorted(unknown)[0]!r}")
        uri = robot.get("uri")
        if not isinstance(uri, str) or not uri.startswith(URI_SCHEMES):
            raise _fail(f"{where}.uri", f"must be a cflib URI (radio://, udp://...), got {uri!r}")
        type_name = robot.get("type")
        if type_name is not None and type_name not in types:
            raise _fail(f"{where}.type", f"{type_name!r} is not in robot_types")
        robot_type = types.get(type_name, {}) or {}
        role = robot.get("role", "follower")
        if role not in ("leader", "follower"):
            raise _fail(f"{where}.role", f"must be 'leader' or 'follower', got {role!r}")
        vehicle = robot.get("vehicle") or robot_type.get("vehicle") or type_name
        if not vehicle:
            raise _fail(where, "needs a 'type' (or 'vehicle') naming its vehicle")
        battery = robot_type.get("battery", {}) or {}
        params = {**common_params,
                  **_parse_firmware_params(robot_type.get("firmware_params"),
                                           f"{source}: robot_types.{type_name}.firmware_params"),
                  **_parse_firmware_params(robot.get("firmware_params"),
                                           f"{where}.firmware_params")}
        drones.append(CrazyflieEntry(
            name=str(name), role=role, uri=uri, vehicle=str(vehicle),
            initial_position=_float3(robot.get("initial_position", (0, 0, 0)),
                                     f"{where}.initial_position"),
            rigid_body=str(robot.get("rigid_body", name)),
            voltage_warning_v=float(battery.get("voltage_warning", 3.8)),
            voltage_critical_v=float(battery.get("voltage_critical", 3.7)),
            firmware_params=tuple(params.items()),
        ))
    if not drones:
        raise _fail(source, "no enabled robots")
    for field_name in ("uri", "rigid_body"):
        values = [getattr(d, field_name) for d in drones]
        duplicates = sorted({v for v in values if values.count(v) > 1})
        if duplicates:
            raise _fail(source, f"two robots share the {field_name} {duplicates[0]!r}")
    if [d.role for d in drones].count("leader") != 1:
        raise _fail(source, "exactly one robot must have role: leader")
    platform = _parse_platform(document.get("platform"), f"{source}: platform")
    if platform is not None and platform.rigid_body in {d.rigid_body for d in drones}:
        raise _fail(f"{source}: platform.rigid_body",
                    f"{platform.rigid_body!r} is also a drone's rigid body")
    return SwarmFile(drones, _parse_safety(document.get("safety") or {}, f"{source}: safety"),
                     platform)


def _parse_platform(section: Any, where: str) -> PlatformBody | None:
    if section is None:
        return None
    if not isinstance(section, dict):
        raise _fail(where, "must be a mapping with rigid_body (and pad_offset_m, "
                           "yaw_offset_rad)")
    unknown = sorted(set(section) - {"rigid_body", "pad_offset_m", "yaw_offset_rad"})
    if unknown:
        raise _fail(where, f"unknown key {unknown[0]!r} (known: pad_offset_m, rigid_body, "
                           "yaw_offset_rad)")
    name = section.get("rigid_body")
    if not isinstance(name, str) or not name.strip():
        raise _fail(f"{where}.rigid_body", f"must name the robot's rigid body, got {name!r}")
    offset = _float3(section.get("pad_offset_m", (0, 0, 0)), f"{where}.pad_offset_m")
    if not all(math.isfinite(v) and abs(v) <= 5.0 for v in offset):
        raise _fail(f"{where}.pad_offset_m", f"must be finite and within 5 m, got {offset}")
    try:
        yaw = float(section.get("yaw_offset_rad", 0.0))
    except (TypeError, ValueError):
        raise _fail(f"{where}.yaw_offset_rad",
                    f"must be a number, got {section.get('yaw_offset_rad')!r}") from None
    if not math.isfinite(yaw) or abs(yaw) > 2 * math.pi:
        raise _fail(f"{where}.yaw_offset_rad", f"must be within -2 pi to 2 pi rad, got {yaw}")
    return PlatformBody(name, offset, yaw)


def _parse_firmware_params(section: Any, where: str) -> dict[str, float]:
    """crazyswarm2's `firmware_params: {group: {name: value}}` as {"group.name": value}.
    Numbers only (YAML 1.1 reads `1e-3` as a string: taken as the number it spells)."""
    if section is None:
        return {}
    if not isinstance(section, dict):
        raise _fail(where, "must be a mapping of parameter group to {name: value}")
    out: dict[str, float] = {}
    for group, names in section.items():
        if not isinstance(names, dict):
            raise _fail(f"{where}.{group}", "must be a mapping of parameter name to value")
        for name, value in names.items():
            key = f"{where}.{group}.{name}"
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise _fail(key, f"must be a number, got {value!r}") from None
            if not math.isfinite(number):
                raise _fail(key, f"must be a finite number, got {value!r}")
            out[f"{group}.{name}"] = number
    return out


def _parse_safety(section: Any, where: str) -> SafetyLimits:
    if not isinstance(section, dict):
        raise _fail(where, "must be a mapping of SafetyLimits fields")
    known = {f.name for f in fields(SafetyLimits)}
    unknown = sorted(set(section) - known)
    if unknown:
        raise _fail(where, f"unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    values: dict[str, Any] = {}  # SafetyLimits' keyword arguments, of their several types
    for key, value in section.items():
        if key.startswith("fence_"):
            values[key] = _float3(value, f"{where}.{key}")
        elif key == "breach_action":
            values[key] = str(value)
        else:
            try:
                values[key] = float(value)
            except (TypeError, ValueError):
                raise _fail(f"{where}.{key}", f"must be a number, got {value!r}") from None
    try:
        return SafetyLimits(**values)
    except ValueError as err:
        raise _fail(where, str(err)) from None


def load_swarm_file(path: str | Path) -> SwarmFile:
    """Read and check a crazyflies.yaml-style swarm file."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as err:
        raise _fail(str(path), f"cannot read ({err.strerror})") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark else ""
        raise _fail(str(path), f"not valid YAML{line}") from None
    return parse_swarm(document, str(path))
