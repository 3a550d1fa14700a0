"""Files written all or nothing: a reader (or a crash) never sees half a file.

Each writer puts the content in a hidden temporary file beside the target, then renames it over
the target (`os.replace` is atomic on one file system)."""

from __future__ import annotations

import json
import os
from pathlib import Path


def partial_path(path: Path) -> Path:
    """The temporary name `path` is written under before it is put in place."""
    return path.with_name(f".{path.name}.partial")


def write_text_atomic(path: Path, text: str) -> None:
    tmp = partial_path(path)
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json_atomic(path: Path, document: dict, *, allow_nan: bool = False) -> None:
    """`document` as indented JSON at `path`; non-finite numbers are an error unless allowed."""
    write_text_atomic(path, json.dumps(document, indent=1, allow_nan=allow_nan))
