"""The simulator as a Crazyflie swarm for other tools: a Bitcraze-style cflib script, run
unchanged apart from its URI, flies a served drone where it asked."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.sim.crtp.sitl import SitlSimulator  # noqa: E402
from swarmhive.sitl import SitlProcesses  # noqa: E402
from tests.hardware.conftest import START, free_base_port, time_bound  # noqa: E402

SCRIPT = Path(__file__).parent / "scripts" / "motion_commander_forward.py"
HEIGHT_M, FORWARD_M = 0.5, 0.5  # what the script asks for
TOLERANCE_M = 0.05  # issue 19's target
DRONE = 1  # a follower: a stock Crazyflie 2.1


@pytest.fixture
def time_limit():
    """A world process to start, the estimator to converge (5 s of log samples), a 12 s flight."""
    with time_bound(90.0):
        yield


def test_motion_commander_script_flies_where_it_asked(tmp_path):
    sitl = SitlProcesses(load_scenario(), seed=3, start_positions=START,
                         base_port=free_base_port(3), camera=False, mocap_bridge=True)
    with sitl:
        env = {**os.environ, "CFLIB_URI": sitl.uris[DRONE]}
        script = subprocess.Popen([sys.executable, str(SCRIPT)], cwd=tmp_path, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        track = []
        while script.poll() is None:
            track.append(np.array(sitl.report()["positions"])[DRONE])
            time.sleep(0.05)
        output = script.stdout.read() if script.stdout else ""
        assert script.returncode == 0, output
        time.sleep(0.5)  # the last centimetres after the stop setpoint
        truth = sitl.report()
    track = np.array(track)
    start = START[DRONE]
    top = track[track[:, 2] > HEIGHT_M - 0.1]
    assert len(top), f"never got near {HEIGHT_M} m: highest {track[:, 2].max():.3f} m"
    hover_before = top[0]  # the first moment at height: before the forward leg
    end = np.array(truth["positions"])[DRONE]
    assert truth["status"][DRONE] == "LANDED_FLOOR", truth["status"]
    np.testing.assert_allclose(end[:2], start[:2] + [FORWARD_M, 0.0], atol=TOLERANCE_M)
    assert abs(np.median(top[:, 2]) - HEIGHT_M) < TOLERANCE_M, "hover height"
    assert abs(hover_before[1] - start[1]) < TOLERANCE_M
    assert truth["refused"][DRONE] == {}, "the script sent nothing the simulated firmware refused"
    others = np.delete(np.array(truth["positions"]), DRONE, axis=0)
    np.testing.assert_allclose(others, np.delete(START, DRONE, axis=0), atol=0.01)


def test_mocap_bridge_converges_the_estimators_without_any_client():
    for bridge, converged in ((True, True), (False, False)):
        sim = SitlSimulator(load_scenario(), seed=3, start_positions=START,
                            base_port=free_base_port(3), mocap_bridge=bridge)
        with sim:
            time.sleep(1.0)
            with sim.server.lock:
                std_m = [float(np.sqrt(d.variance.max())) for d in sim.server.drones]
        assert all((s < 0.02) == converged for s in std_m), (bridge, std_m)
