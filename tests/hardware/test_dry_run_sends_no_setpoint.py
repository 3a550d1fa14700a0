"""`fly --backend cflib --dry-run` sends no setpoint (docs/hardware.md, section 7): every
simulated Crazyflie's commander is still off afterwards, having received no streamed setpoint,
no high-level command and nothing it refused; the dry run did talk to each drone."""

from __future__ import annotations

import math

import pytest

zmq = pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.cli import fly_hardware  # noqa: E402
from tests.hardware.conftest import START, CameraHeartbeats  # noqa: E402
from tests.hardware.test_cli_dry_run import _mock_bodies, _swarm_file  # noqa: E402


def test_a_passing_dry_run_sends_no_setpoint_to_any_drone(sitl, tmp_path):
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    camera = CameraHeartbeats()
    try:
        result = fly_hardware(scenario, "paper", tmp_path / "out", _swarm_file(sitl, tmp_path),
                              _mock_bodies(names, START), camera.address, True, quiet=True)
    finally:
        camera.close()
    assert all(line.startswith("[ok]") for line in result["dry_run"]), result["dry_run"]
    for drone in sitl.server.drones:
        assert drone.packets_received > 0, drone.name  # it was reached
        assert drone.source == "off" and drone.low is None, drone.name
        assert drone.last_low_t == -math.inf and drone.segment is None, drone.name
        assert not drone.refused, (drone.name, drone.refused)
        assert not drone.armed
