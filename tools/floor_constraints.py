"""The dependency floors of pyproject.toml as pip constraints, for `make floors`, which installs
them and runs the tests on them. A floor of two parts (`numpy>=1.26`) is pinned to its series
(`numpy==1.26.*`: the newest patch release of it); a floor of three parts or more, or with a
post-release (`typer>=0.27.2`, `pupil-apriltags>=1.0.4.post4`), to that release exactly.

    python tools/floor_constraints.py constraints    # name==floor, one per line
    python tools/floor_constraints.py requirements   # what `make floors` installs

The hardware extra's libraries are left out: cflib pins numpy and scipy releases of its own
(`~=2.2`, `~=1.14`), so it cannot share an environment with the core's floors; its floor is
the one `make test` installs against. The linters and type stubs are not needed to run tests.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"
NOT_AT_FLOORS = {"cflib", "motioncapture", "ruff", "mypy", "scipy-stubs", "types-pyyaml"}
_FLOOR = re.compile(r"^\s*([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([^,;\s]+)\s*$")


def _requirements() -> list[str]:
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    extras = project["optional-dependencies"]
    return [*project["dependencies"], *extras["cluster"], *extras["test"]]


def floors() -> dict[str, tuple[str, str]]:
    """name -> (extras, floor) of every requirement with a `>=` floor, but those left out."""
    found: dict[str, tuple[str, str]] = {}
    for requirement in _requirements():
        match = _FLOOR.match(requirement)
        if match is None:
            raise SystemExit(f"floor_constraints: no single '>=' floor in {requirement!r}")
        name, extras, floor = match.group(1), match.group(2) or "", match.group(3)
        if name.lower() not in NOT_AT_FLOORS:
            found[name] = (extras, floor)
    return found


def pin(floor: str) -> str:
    return f"=={floor}.*" if re.fullmatch(r"\d+\.\d+", floor) else f"=={floor}"


def main(argv: list[str]) -> int:
    mode = argv[1] if len(argv) > 1 else ""
    if mode == "constraints":
        found = floors()
        print("\n".join(f"{name}{pin(floor)}" for name, (_, floor) in found.items()))
        if "dask" in found:  # dask[distributed]: one floor for two packages released together
            print(f"distributed{pin(found['dask'][1])}")
        return 0
    if mode == "requirements":
        print("\n".join(f"{name}{extras}>={floor}" for name, (extras, floor) in floors().items()))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
