"""Suite-wide settings: which tests run on the wall clock, and hypothesis in CI."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

# Tests that fly in real time (the CRTP emulator, cflib over UDP, ZeroMQ camera streams, the
# software-in-the-loop flight) run in their own serial pass of `make test`, after the parallel
# pass: a second xdist worker flying trials on the same cores would starve their threads.
_REALTIME = ("tests/hardware/", "tests/sim/test_crtp.py")

# CI explores the same examples on every run (a failure is reproducible from the log); a
# developer's run keeps drawing new ones. Known failures stay covered by @example.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    root = Path(config.rootpath)
    for item in items:
        relative = Path(item.fspath).resolve().relative_to(root).as_posix()
        if relative.startswith(_REALTIME):
            item.add_marker(pytest.mark.realtime)
        if relative.startswith("tests/hardware/"):
            # A thread that dies with a traceback (cflib's link threads, our mocap and camera
            # readers) is what a lab would see on its terminal: a failure, not a warning.
            item.add_marker(pytest.mark.filterwarnings(
                "error::pytest.PytestUnhandledThreadExceptionWarning"))
