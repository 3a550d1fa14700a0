"""`swarmhive --version` prints the installed package's version and exits 0."""

import subprocess
import sys
from importlib.metadata import version

from swarmhive.cli import main


def test_version_flag_prints_the_installed_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"swarmhive {version('swarmhive')}"


def test_version_flag_from_a_shell():
    done = subprocess.run([sys.executable, "-m", "swarmhive.cli", "--version"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.startswith("swarmhive ") and not done.stderr
