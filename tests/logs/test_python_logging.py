"""Logging configured once: library warnings reach the output folder's log, not the terminal."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

SCRIPT = textwrap.dedent("""
    import logging, sys, warnings
    from pathlib import Path
    from swarmhive.logs.python_logging import configure_logging, log_to_file
    configure_logging()
    logging.getLogger("cflib.crazyflie").warning("link to radio://0/80 lost")
    warnings.warn("a library's deprecation", DeprecationWarning, stacklevel=1)
    log_to_file(Path(sys.argv[1]))
    logging.getLogger("foxglove").error("after the folder is known")
""")


def test_library_warnings_go_to_the_log_file_not_the_terminal(tmp_path: Path) -> None:
    out = tmp_path / "flight"
    run = subprocess.run([sys.executable, "-W", "always", "-c", SCRIPT, str(out)],
                         capture_output=True, text=True, check=True)
    assert run.stderr == "" and run.stdout == ""
    text = (out / "swarmhive.log").read_text()
    assert "cflib.crazyflie: link to radio://0/80 lost" in text  # buffered before the folder
    assert "a library's deprecation" in text
    assert "foxglove: after the folder is known" in text
