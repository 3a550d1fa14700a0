"""Read a flight log back for replay, checked at the edge: one line per problem.

`read_flight_log(path)` returns what the ground station was built from (scenario, method), what
it received each tick (`Observations`, rebuilt exactly) and what it sent (setpoints) and did
(phase changes). A file that is not a complete MCAP log, lacks a topic, carries a scenario that
fails validation, a non-finite number, a time going backwards or an array of the wrong shape for
the scenario's drones raises `LogError`, whose message names the topic and field and the
problem (the CLI prints it and exits 2).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from mcap.records import Channel, Footer, Message
from mcap.stream_reader import StreamReader

from swarmhive.config import Scenario, ScenarioError, parse_scenario
from swarmhive.logs.topics import (
    CONFIG_TOPIC,
    OBSERVATIONS_TOPIC,
    PHASE_TOPIC,
    SETPOINTS_TOPIC,
)
from swarmhive.mission.interface import MocapFrame, Mode, Observations, TagDetection
from swarmhive.mission.phases import Phase

MCAP_MAGIC = b"\x89MCAP0\r\n"
TIME_TOLERANCE_S = 1e-6  # a stamp this far past the tick still counts as "by the tick"
_MODES = {int(m) for m in Mode}
_PHASES = {p.value for p in Phase}


class LogError(ValueError):
    """A flight log that cannot be replayed. `str(err)` is one line naming the field."""


@dataclass(frozen=True)
class LoggedCommands:
    """The setpoints the ground station sent, one row per tick (arrays over ticks T, drones N)."""

    t: np.ndarray  # (T,) s
    modes: np.ndarray  # (T, N) int, mission.interface.Mode values
    positions: np.ndarray  # (T, N, 3) m
    velocities: np.ndarray  # (T, N, 3) m/s
    accelerations: np.ndarray  # (T, N, 3) m/s^2
    yaws: np.ndarray  # (T, N) rad


@dataclass(frozen=True)
class LoggedPhase:
    t: float
    phase: str
    reason: str


@dataclass(frozen=True)
class LoggedFlight:
    path: Path
    scenario: Scenario
    method: str
    drone_names: list[str]
    observations: list[Observations]
    commands: LoggedCommands
    phases: list[LoggedPhase]


def read_flight_log(path: str | Path) -> LoggedFlight:
    """Read and check a flight log written by logs.FlightLog. Raises LogError (one line)."""
    path = Path(path)
    messages = _read_topics(path)
    try:
        return _flight(path, messages)
    except LogError as err:
        raise LogError(f"{path}: {err}") from None


def _flight(path: Path, messages: dict[str, list[bytes]]) -> LoggedFlight:
    for topic in (CONFIG_TOPIC, OBSERVATIONS_TOPIC, SETPOINTS_TOPIC):
        if not messages[topic]:
            raise LogError(f"{topic}: missing (not a log written for replay: no mission "
                           "config, observations or setpoints)")
    if len(messages[CONFIG_TOPIC]) != 1:
        raise LogError(f"{CONFIG_TOPIC}: {len(messages[CONFIG_TOPIC])} messages, expected one")
    scenario, method, names = _config(_json(CONFIG_TOPIC, messages[CONFIG_TOPIC][0]))
    n = len(scenario.drones)
    observations = _observations(messages[OBSERVATIONS_TOPIC], n)
    commands = _commands(messages[SETPOINTS_TOPIC], names)
    if len(commands.t) != len(observations):
        raise LogError(f"{SETPOINTS_TOPIC}: {len(commands.t)} messages for "
                       f"{len(observations)} ticks of {OBSERVATIONS_TOPIC}")
    for k, (t_command, obs) in enumerate(zip(commands.t, observations, strict=True)):
        if t_command != obs.t:
            raise LogError(f"{SETPOINTS_TOPIC}[{k}].t: {t_command!r} s, but tick {k} of "
                           f"{OBSERVATIONS_TOPIC} is at {obs.t!r} s")
    phases = _phases(messages[PHASE_TOPIC])
    return LoggedFlight(path, scenario, method, names, observations, commands, phases)


# --- the file ------------------------------------------------------------------------------


def _read_topics(path: Path) -> dict[str, list[bytes]]:
    """The raw messages of the replay topics, in file order."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise LogError(f"{path}: cannot read the file ({err.strerror})") from None
    if not data.startswith(MCAP_MAGIC):
        raise LogError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
    if len(data) < 2 * len(MCAP_MAGIC) or not data.endswith(MCAP_MAGIC):
        raise LogError(f"{path}: truncated ({len(data)} bytes and no MCAP end magic: cut "
                       "short, or still being written)")
    wanted = {CONFIG_TOPIC, OBSERVATIONS_TOPIC, SETPOINTS_TOPIC, PHASE_TOPIC}
    messages: dict[str, list[bytes]] = {topic: [] for topic in wanted}
    topics: dict[int, str] = {}
    footer = False
    # No record can be longer than the file: a corrupt length field must not allocate more.
    reader = StreamReader(io.BytesIO(data), validate_crcs=True, record_size_limit=len(data))
    try:
        for record in reader.records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                topic = topics.get(record.channel_id)
                if topic in wanted:
                    messages[topic].append(record.data)
            elif isinstance(record, Footer):
                footer = True
    except Exception as err:  # noqa: BLE001 - any parse failure of a foreign file is bad input
        detail = " ".join(str(err).split())[:120] or type(err).__name__
        raise LogError(f"{path}: corrupt or truncated MCAP ({detail})") from None
    if not footer:
        raise LogError(f"{path}: truncated (no MCAP footer)")
    return messages


def _json(where: str, data: bytes) -> dict:
    try:
        document = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        raise LogError(f"{where}: not a JSON message") from None
    if not isinstance(document, dict):
        raise LogError(f"{where}: not a JSON object")
    return document


# --- fields --------------------------------------------------------------------------------


def _field(document: dict, key: str, where: str, kind: type | tuple[type, ...]):
    if key not in document:
        raise LogError(f"{where}.{key}: missing")
    value = document[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise LogError(f"{where}.{key}: expected {_kind_name(kind)}, got "
                       f"{type(value).__name__}")
    return value


def _kind_name(kind) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)


def _time(document: dict, key: str, where: str) -> float:
    value = float(_field(document, key, where, (int, float)))
    if not np.isfinite(value):
        raise LogError(f"{where}.{key}: non-finite time {value}")
    return value


def _array(document: dict, key: str, shape: tuple[int, ...], where: str,
           finite_rows: np.ndarray | None = None) -> np.ndarray:
    """document[key] as a float array of `shape`; JSON null reads as NaN. Every entry must be
    finite, or, with `finite_rows` (N,) bool, those rows only (a stale mocap row may be NaN)."""
    if key not in document:
        raise LogError(f"{where}.{key}: missing")
    value = document[key]
    where = f"{where}.{key}"
    try:
        array = np.array(value, dtype=float)  # None -> nan
    except (TypeError, ValueError):
        raise LogError(f"{where}: not an array of numbers") from None
    if array.shape != shape:
        raise LogError(f"{where}: shape {array.shape}, expected {shape}")
    check = array if finite_rows is None else array[finite_rows]
    if not np.isfinite(check).all():
        raise LogError(f"{where}: non-finite value")
    return array


def _flags(value, n: int, where: str) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(v, bool) for v in value):
        raise LogError(f"{where}: expected a list of booleans")
    if len(value) != n:
        raise LogError(f"{where}: {len(value)} entries, expected {n} (one per drone)")
    return np.array(value, dtype=bool)


# --- topics --------------------------------------------------------------------------------


def _config(document: dict) -> tuple[Scenario, str, list[str]]:
    where = CONFIG_TOPIC
    text = _field(document, "scenario_yaml", where, str)
    method = _field(document, "method", where, str)
    names = _field(document, "drone_names", where, list)
    try:
        scenario_document = yaml.safe_load(text)
    except yaml.YAMLError:
        raise LogError(f"{where}.scenario_yaml: not valid YAML") from None
    try:
        scenario = parse_scenario(scenario_document)
    except ScenarioError as err:
        raise LogError(f"{where}.scenario_yaml: {err}") from None
    if method not in scenario.methods:
        raise LogError(f"{where}.method: unknown method {method!r} (the scenario has "
                       f"{', '.join(sorted(scenario.methods))})")
    expected = [d.name for d in scenario.drones]
    if names != expected:
        raise LogError(f"{where}.drone_names: {names!r} are not the scenario's drones "
                       f"{expected!r}")
    return scenario, method, names


def _observations(raw: list[bytes], n: int) -> list[Observations]:
    ticks = []
    t_prev = last_capture = -np.inf
    for k, data in enumerate(raw):
        where = f"{OBSERVATIONS_TOPIC}[{k}]"
        document = _json(where, data)
        t = _time(document, "t", where)
        if t <= t_prev:
            raise LogError(f"{where}.t: time goes backwards ({t!r} s after {t_prev!r} s)")
        t_prev = t
        frames = []
        for j, frame in enumerate(_field(document, "mocap", where, list)):
            at = f"{where}.mocap[{j}]"
            if not isinstance(frame, dict):
                raise LogError(f"{at}: not a JSON object")
            t_capture = _time(frame, "t_capture", at)
            if t_capture < last_capture:
                raise LogError(f"{at}.t_capture: time goes backwards ({t_capture!r} s after "
                               f"{last_capture!r} s)")
            if t_capture > t + TIME_TOLERANCE_S:
                raise LogError(f"{at}.t_capture: {t_capture!r} s is after the tick ({t!r} s)")
            last_capture = t_capture
            valid = _flags(_field(frame, "valid", at, list), n, f"{at}.valid")
            frames.append(MocapFrame(
                t_capture, _array(frame, "positions", (n, 3), at, valid),
                _array(frame, "quaternions", (n, 4), at, valid), valid))
        detections = [_detection(d, f"{where}.detections[{j}]", t) for j, d in
                      enumerate(_field(document, "detections", where, list))]
        link_ok = document.get("link_ok")
        if link_ok is not None:
            link_ok = _flags(link_ok, n, f"{where}.link_ok")
        ticks.append(Observations(t, frames, detections, link_ok))
    return ticks


def _detection(document, where: str, t: float) -> TagDetection:
    if not isinstance(document, dict):
        raise LogError(f"{where}: not a JSON object")
    t_capture = _time(document, "t_capture", where)
    t_arrival = _time(document, "t_arrival", where)
    if not t_capture <= t_arrival <= t + TIME_TOLERANCE_S:
        raise LogError(f"{where}: times out of order (captured {t_capture!r} s, arrived "
                       f"{t_arrival!r} s, tick {t!r} s)")
    return TagDetection(
        t_capture, t_arrival, _field(document, "tag_id", where, int),
        _array(document, "position_m", (3,), where),
        _array(document, "rotation", (3, 3), where),
        _array(document, "corners_px", (4, 2), where),
        _field(document, "predicted", where, bool),
        float(_field(document, "decision_margin", where, (int, float))))


def _commands(raw: list[bytes], names: list[str]) -> LoggedCommands:
    n = len(names)
    t = np.empty(len(raw))
    modes = np.empty((len(raw), n), dtype=int)
    vectors = {key: np.empty((len(raw), n, 3)) for key in
               ("position", "velocity", "acceleration")}
    yaws = np.empty((len(raw), n))
    for k, data in enumerate(raw):
        where = f"{SETPOINTS_TOPIC}[{k}]"
        document = _json(where, data)
        t[k] = _time(document, "t", where)
        if k and t[k] <= t[k - 1]:
            raise LogError(f"{where}.t: time goes backwards ({t[k]!r} s after {t[k - 1]!r} s)")
        drones = _field(document, "drones", where, list)
        if len(drones) != n:
            raise LogError(f"{where}.drones: {len(drones)} entries, expected {n} (one per "
                           "drone)")
        for i, drone in enumerate(drones):
            at = f"{where}.drones[{i}]"
            if not isinstance(drone, dict):
                raise LogError(f"{at}: not a JSON object")
            if drone.get("name") != names[i]:
                raise LogError(f"{at}.name: {drone.get('name')!r}, expected {names[i]!r}")
            mode = _field(drone, "mode", at, int)
            if mode not in _MODES:
                raise LogError(f"{at}.mode: {mode} is not a Mode ({sorted(_MODES)})")
            modes[k, i] = mode
            for key, rows in vectors.items():
                rows[k, i] = _array(drone, key, (3,), at)
            yaws[k, i] = _array(drone, "yaw", (), at)
    return LoggedCommands(t, modes, vectors["position"], vectors["velocity"],
                          vectors["acceleration"], yaws)


def _phases(raw: list[bytes]) -> list[LoggedPhase]:
    phases: list[LoggedPhase] = []
    for k, data in enumerate(raw):
        where = f"{PHASE_TOPIC}[{k}]"
        document = _json(where, data)
        t = _time(document, "t", where)
        if phases and t < phases[-1].t:
            raise LogError(f"{where}.t: time goes backwards ({t!r} s after {phases[-1].t!r} s)")
        phase = _field(document, "phase", where, str)
        if phase not in _PHASES:
            raise LogError(f"{where}.phase: unknown phase {phase!r}")
        phases.append(LoggedPhase(t, phase, _field(document, "reason", where, str)))
    return phases
