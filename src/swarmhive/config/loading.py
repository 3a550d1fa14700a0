"""Scenario files: YAML loading, `base:` inheritance, and one-line errors that name the field.

A scenario file may say `base: NAME` (a shipped scenario, e.g. `paper`) or `base: FILE` (a path,
relative to the file that names it) and give only what it changes: mappings merge key by key,
any other value (a number, a list) replaces the base's. Bases may themselves have bases; a loop
is an error.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from swarmhive.config.base import ScenarioError
from swarmhive.config.scenario import Scenario

MAX_BASE_DEPTH = 16  # a chain of bases longer than this is a mistake, not a design


def _format_error(err: ValidationError) -> str:
    first = err.errors()[0]
    # A key may be any string in a document: one that would break the line is shown quoted.
    parts = [str(part) if str(part).isprintable() and str(part) else ascii(str(part))
             for part in first["loc"]]
    location = ".".join(parts) or "scenario"
    message = " ".join(first["msg"].split())
    if first["type"] == "extra_forbidden":
        message = "unknown key (check the spelling)"
    elif message.startswith("Value error, "):
        message = message.removeprefix("Value error, ")
        if not first["loc"] and ": " in message:
            return message  # a whole-scenario check that names its own field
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


def _is_shipped_name(name: str) -> bool:
    """A bare name that is no file on disk (no suffix, no folder) names a shipped scenario."""
    path = Path(name)
    return (not path.exists() and path.name == name and path.suffix == ""
            and name in shipped_scenarios())


def _read(source: str, relative_to: Path | None) -> tuple[str, str, Path | None]:
    """(text, where for errors, folder its own bases are relative to) of a scenario source."""
    if _is_shipped_name(source) and (relative_to is None
                                     or not (relative_to / source).exists()):
        return shipped_text(source), f"{source}.yaml", None
    path = Path(source) if relative_to is None else relative_to / source
    try:
        return path.read_text(), str(path), path.resolve().parent
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read the file ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (not UTF-8)") from None


def _parse_yaml(text: str, where: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{where}: not valid YAML{line}") from None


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
    document = _parse_yaml(text, where)
    if not isinstance(document, dict):
        raise ScenarioError(f"{where}: the document must be a mapping of keys to values")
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
