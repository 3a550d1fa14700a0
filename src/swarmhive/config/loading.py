"""Scenario files: YAML loading, `base:` inheritance, and one-line errors that name the field.

A scenario file may say `base: NAME` (a shipped scenario, e.g. `paper`) or `base: FILE` (a path,
relative to the file that names it) and give only what it changes: mappings merge key by key,
any other value (a number, a list) replaces the base's. Bases may themselves have bases; a loop
is an error.
"""

from __future__ import annotations

import os
import re
import stat
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from swarmhive.config.base import ScenarioError
from swarmhive.config.scenario import Scenario

MAX_BASE_DEPTH = 16  # a chain of bases longer than this is a mistake, not a design
# The paper's scenario is 5 kB and five levels deep: a file larger or deeper than these is
# not a scenario (nor is an alias, whose expansion has no bound: `base:` is how files share).
MAX_FILE_BYTES = 1_000_000
MAX_NESTING = 32


class _Refused(yaml.YAMLError):
    """A YAML document this loader refuses: `reason` says why, `mark` where."""

    def __init__(self, reason: str, mark: Any) -> None:
        super().__init__(reason)
        self.reason, self.mark = reason, mark


class ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader with the edge checks of a scenario file: no aliases, no key given
    twice in a mapping, at most MAX_NESTING levels, and YAML 1.2 floats (`2e-8`, `1e6`: PyYAML
    alone reads them as strings, which a number field refuses)."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise _Refused(f"aliases are not allowed (*{event.anchor})", event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_NESTING:
                raise _Refused(f"nested more than {MAX_NESTING} levels deep",
                               self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}  # key -> its first line (0-based)
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key, line = self.construct_object(key_node, deep=True), key_node.start_mark.line
                try:
                    first = seen.get(key)
                except TypeError:
                    continue  # an unhashable key: the safe loader itself names it
                if first is not None:
                    where = (f"line {line + 1}" if first == line
                             else f"lines {first + 1} and {line + 1}")
                    raise _Refused(f"key {_shown(key)} given twice ({where})", None)
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _shown(key: Any) -> str:
    text = repr(key)
    return text if len(text) <= 40 and text.isprintable() else ascii(text[:40])


# What a field of each scalar type takes, for the errors of a value of another type.
_EXPECTED = {"float_type": "a number", "int_type": "a whole number",
             "bool_type": "true or false"}


_NAMED = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*): ")  # a model check's message naming a field


def _described(value: Any) -> str:
    """A value as a one-line error shows it: short, in the scenario file's words."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, int | float):
        return repr(value) if len(repr(value)) <= 24 else f"{value:.3g}"
    if isinstance(value, str):
        return f"the text {_shown(value)}"
    return {"list": "a list", "dict": "a mapping", "tuple": "a list"}.get(
        type(value).__name__, type(value).__name__)


def _format_error(err: ValidationError) -> str:
    first = err.errors()[0]
    # A key may be any string in a document: one that would break the line is shown quoted.
    parts = [str(part) if str(part).isprintable() and str(part) else ascii(str(part))
             for part in first["loc"]]
    location = ".".join(parts) or "scenario"
    message = " ".join(first["msg"].split())
    if first["type"] == "extra_forbidden":
        message = "unknown key (check the spelling)"
    elif first["type"] in _EXPECTED:
        message = f"expected {_EXPECTED[first['type']]}, got {_described(first['input'])}"
    elif first["type"] == "finite_number":
        message = f"must be a finite number, got {_described(first['input'])}"
    elif message.startswith("Value error, "):
        message = message.removeprefix("Value error, ")
        if not first["loc"] and ": " in message:
            return message  # a whole-scenario check that names its own field
        named = _NAMED.match(message)
        if named:  # a section's check naming its field: `mission.x: ...` or `x: ...`
            field = named.group(1)
            if field.startswith(f"{location}."):
                return message
            return f"{location}.{message}"
    return f"{location}: {message}"


def parse_scenario(document: Any) -> Scenario:
    """Validate a resolved scenario document (a dict, no `base`). Raises ScenarioError with one
    line."""
    if not isinstance(document, dict):
        raise ScenarioError("scenario: the document must be a mapping of keys to values")
    try:
        return Scenario.model_validate(document)
    except ValidationError as err:
        raise ScenarioError(_format_error(err)) from None


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in `swarmhive/scenarios/` (e.g. "paper", "circle")."""
    return sorted(entry.name.removesuffix(".yaml")
                  for entry in resources.files("swarmhive.scenarios").iterdir()
                  if entry.name.endswith(".yaml"))


def shipped_text(name: str) -> str:
    """The shipped scenario `name`'s file as written (its `base:` line and changes)."""
    return resources.files("swarmhive.scenarios").joinpath(f"{name}.yaml").read_text()


def default_scenario_text() -> str:
    """The paper scenario's file as shipped (it has no base)."""
    return shipped_text("paper")


def _exists(path: Path) -> bool:
    """Whether `path` exists; a name the system cannot look up (too long) does not."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def _is_shipped_name(name: str) -> bool:
    """A bare name that is no file on disk (no suffix, no folder) names a shipped scenario."""
    path = Path(name)
    return (not _exists(path) and path.name == name and path.suffix == ""
            and name in shipped_scenarios())


def read_scenario_file(path: Path) -> str:
    """The text of a scenario file: a regular file (not a folder, a device or a pipe) of at
    most MAX_FILE_BYTES bytes of UTF-8. Raises ScenarioError with one line."""
    if "\0" in str(path):
        raise ScenarioError(f"{ascii(str(path))}: not a file name")
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise ScenarioError(f"{path}: {kind}, not a scenario file")
        if info.st_size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path}: {info.st_size} bytes, larger than a scenario file "
                                f"can be ({MAX_FILE_BYTES} bytes)")
        with open(path, "rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read the file ({err.strerror})") from None
    if len(data) > MAX_FILE_BYTES:  # it grew since the stat
        raise ScenarioError(f"{path}: larger than a scenario file can be "
                            f"({MAX_FILE_BYTES} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (not UTF-8)") from None


def _read(source: str, relative_to: Path | None) -> tuple[str, str, Path | None]:
    """(text, where for errors, folder its own bases are relative to) of a scenario source."""
    if "\0" in source:
        raise ScenarioError(f"{ascii(source)}: not a file name")
    if _is_shipped_name(source) and (relative_to is None
                                     or not _exists(relative_to / source)):
        return shipped_text(source), f"{source}.yaml", None
    path = Path(source) if relative_to is None else relative_to / source
    return read_scenario_file(path), str(path), path.resolve().parent


def parse_yaml(text: str, where: str) -> Any:
    """`text` read as YAML by ScenarioLoader. Raises ScenarioError, one line starting with
    `where`, for text that is no YAML or that the loader refuses (an alias, a key given twice,
    too deep)."""
    try:
        return yaml.load(text, Loader=ScenarioLoader)  # a SafeLoader: builds no objects
    except _Refused as err:
        line = f" at line {err.mark.line + 1}" if err.mark is not None else ""
        raise ScenarioError(f"{where}: {err.reason}{line}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{where}: not valid YAML{line}") from None


def _camera_file_beside(document: dict, folder: Path) -> None:
    """A relative `camera.calibration` path names a file beside the scenario file that gives
    it (as `base:` does), wherever the scenario is loaded from: made absolute, in place."""
    camera = document.get("camera")
    if isinstance(camera, dict) and isinstance(camera.get("calibration"), str):
        path = Path(camera["calibration"])
        if not path.is_absolute():
            camera["calibration"] = str(folder / path)


def merge(base: dict, changes: dict) -> dict:
    """`base` with `changes` applied: mappings merge key by key, other values replace."""
    merged = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def resolve_document(source: str, relative_to: Path | None = None,
                     chain: tuple[str, ...] = ()) -> dict:
    """The full document of a scenario source (shipped name or file), its bases applied."""
    text, where, folder = _read(source, relative_to)
    identity = where if folder is None else str(Path(where).resolve())
    if identity in chain:
        loop = " -> ".join([*chain, identity])
        raise ScenarioError(f"base: scenarios form a loop ({loop})")
    if len(chain) >= MAX_BASE_DEPTH:
        raise ScenarioError(f"base: more than {MAX_BASE_DEPTH} scenarios deep at {where}")
    document = parse_yaml(text, where)
    if not isinstance(document, dict):
        raise ScenarioError(f"{where}: the document must be a mapping of keys to values")
    if folder is not None:
        _camera_file_beside(document, folder)
    base = document.pop("base", None)
    if base is None:
        return document
    if not isinstance(base, str) or not base:
        raise ScenarioError(f"{where}: base: must name a shipped scenario or a file")
    parent = resolve_document(base, folder, (*chain, identity))
    return merge(parent, document)


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario file, or the embedded paper scenario when `path` is None.

    A bare name that is no file on disk (no suffix, no folder: `circle`) names a shipped
    scenario, `swarmhive/scenarios/<name>.yaml`; a file of that name in the working folder wins.
    """
    return parse_scenario(resolve_document("paper" if path is None else str(path)))
