"""`swarmhive sitl`: the command a cflib tool is pointed at, run as a user runs it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from cflib.crazyflie import Crazyflie  # noqa: E402
from cflib.crazyflie.log import LogConfig  # noqa: E402
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie  # noqa: E402
from cflib.crazyflie.syncLogger import SyncLogger  # noqa: E402

from swarmhive.hardware.mocap_zmq import ZmqPoseSource  # noqa: E402
from swarmhive.hardware.swarm_file import load_swarm_file  # noqa: E402
from tests.hardware.conftest import free_base_port, time_bound  # noqa: E402
from tests.signals import interruptible

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture
def time_limit():
    """The command starts a world process (a cold interpreter) before it serves: 60 s."""
    with time_bound(60.0):
        yield


def _sitl(*args: str, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.Popen([sys.executable, "-m", "swarmhive.cli", "sitl", *args], cwd=cwd,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=interruptible)


def test_sitl_serves_the_swarm_file_it_writes_until_ctrl_c(tmp_path):
    import cflib.crtp

    base = free_base_port(3)
    command = _sitl("--scenario", "circle", "--crazyflies", "swarm.yaml",
                    "--base-port", str(base), "--seed", "4", cwd=tmp_path)
    try:
        lines = []
        while not lines or not lines[-1].startswith("crazyflies "):
            line = command.stdout.readline() if command.stdout else ""
            assert line, f"sitl ended: {command.stderr.read() if command.stderr else ''}"
            lines.append(line.strip())
        uris = [line.split()[1] for line in lines if " udp://" in line]
        assert uris == [f"udp://127.0.0.1:{base + i}" for i in range(3)]
        (mocap,) = [line.split()[1] for line in lines if line.startswith("mocap ")]
        swarm = load_swarm_file(tmp_path / "swarm.yaml")
        assert [d.uri for d in swarm.drones] == uris
        poses = ZmqPoseSource(mocap.removeprefix("zmq:"), [d.rigid_body for d in swarm.drones])
        try:
            frames = []
            while not frames:
                frames = poses.poll()
        finally:
            poses.close()
        np.testing.assert_allclose(frames[-1].positions,
                                   [d.initial_position for d in swarm.drones], atol=0.01)
        cflib.crtp.init_drivers()
        config = LogConfig(name="kalman", period_in_ms=100)
        config.add_variable("kalman.varPX", "float")
        with SyncCrazyflie(uris[2], cf=Crazyflie()) as scf, SyncLogger(scf, config) as log:
            _, data, _ = next(iter(log))
        # the mocap bridge: the estimator has converged with no extpos from this client
        assert data["kalman.varPX"] < 1e-3
        command.send_signal(signal.SIGINT)
        _, err = command.communicate(timeout=15)
    finally:
        if command.poll() is None:
            command.kill()
    assert command.returncode == 0, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("sitl: stopped"), err


def test_sitl_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path):
    for args, field in ((["--base-port", "80"], "--base-port"),
                        (["--scenario", "no-such-scenario"], "no-such-scenario"),
                        (["--host", "not-an-ip"], "--host")):
        command = _sitl(*args, "--crazyflies", "swarm.yaml", cwd=tmp_path)
        out, err = command.communicate(timeout=30)
        assert command.returncode == 2, err
        assert len(err.strip().splitlines()) == 1 and field in err, err
        assert out == "" and not (tmp_path / "swarm.yaml").exists()
