"""`swarmhive fly --backend cflib --dry-run` (fly_hardware) against the simulator's drones."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

zmq = pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.cflib_backend import CflibBackend  # noqa: E402
from swarmhive.hardware.cli import HardwareInputError, fly_hardware  # noqa: E402
from swarmhive.hardware.swarm_file import load_swarm_file  # noqa: E402
from tests.hardware.conftest import START, CameraHeartbeats, free_tcp_port  # noqa: E402


def _mock_bodies(names, positions) -> str:
    return "mock:" + ";".join(f"{n}({p[0]},{p[1]},{p[2]},1,0,0,0)"
                              for n, p in zip(names, positions, strict=True))


def _swarm_file(sitl, tmp_path, **sections):
    document = {**sitl.crazyflies_document(), **sections}
    # a lab writes robots in any order: the backend orders them as the scenario does
    document["robots"] = dict(reversed(list(document["robots"].items())))
    path = tmp_path / "crazyflies.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_dry_run_passes_with_every_stream_alive_and_arms_nothing(sitl, tmp_path):
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    camera = CameraHeartbeats()
    try:
        result = fly_hardware(scenario, "paper", tmp_path / "out", _swarm_file(sitl, tmp_path),
                              _mock_bodies(names, START), camera.address, True, quiet=True)
    finally:
        camera.close()
    assert all(line.startswith("[ok]") for line in result["dry_run"]), result["dry_run"]
    assert len(result["dry_run"]) == 2 * len(names) + 2
    assert (tmp_path / "out" / "dry_run.txt").read_text().count("[ok]") == 2 * len(names) + 2
    assert not any(d.arming_requests or d.flying for d in sitl.server.drones)
    # No setpoint sent (docs/hardware.md): each drone was reached, yet its commander is still
    # off, having had no streamed setpoint, no high-level command and nothing it refused.
    for drone in sitl.server.drones:
        assert drone.packets_received > 0, drone.name
        assert drone.source == "off" and drone.low is None, drone.name
        assert drone.last_low_t == -math.inf and drone.segment is None, drone.name
        assert not drone.refused, (drone.name, drone.refused)
    assert np.all(sitl.world.positions[:, 2] < 0.01)


def test_dry_run_fails_naming_the_missing_rigid_body_and_camera(sitl, tmp_path):
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    with pytest.raises(HardwareInputError) as err:
        fly_hardware(scenario, "paper", tmp_path / "out", _swarm_file(sitl, tmp_path),
                     _mock_bodies(names[:2], START[:2]), None, True, quiet=True)
    message = str(err.value)
    assert "rigid bodies not seen: follower_3R" in message
    assert "leader camera: no camera stream configured" in message
    assert "\n" not in message


def test_dry_run_checks_the_robots_rigid_body_when_the_swarm_file_declares_it(sitl, tmp_path):
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    swarm = _swarm_file(sitl, tmp_path, platform={"rigid_body": "robot"})
    camera = CameraHeartbeats()
    try:
        seen = fly_hardware(scenario, "paper", tmp_path / "seen", swarm,
                            _mock_bodies([*names, "robot"], [*START, (1.0, 0.0, 0.0)]),
                            camera.address, True, quiet=True)
        with pytest.raises(HardwareInputError) as err:
            fly_hardware(scenario, "paper", tmp_path / "unseen", swarm,
                         _mock_bodies(names, START), camera.address, True, quiet=True)
    finally:
        camera.close()
    assert "[ok] platform robot: " in "\n".join(seen["dry_run"]), seen["dry_run"]
    assert "platform robot: 0 frames of rigid body 'robot'" in str(err.value)


def test_dry_run_fails_when_the_camera_streams_but_its_clock_server_does_not_answer(
        sitl, tmp_path):
    """A firewall that passes the node's stream but not the port after it: every detection
    would wait for a clock offset that never comes. Said before anything flies."""
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    camera = CameraHeartbeats(clock_port=free_tcp_port())  # nothing listens there
    try:
        with pytest.raises(HardwareInputError) as err:
            fly_hardware(scenario, "paper", tmp_path / "out", _swarm_file(sitl, tmp_path),
                         _mock_bodies(names, START), camera.address, True, quiet=True)
    finally:
        camera.close()
    message = str(err.value)
    assert "leader camera:" in message and "does not answer" in message, message
    assert "\n" not in message


def test_firmware_params_reach_each_drones_param_table_over_cflib(sitl, tmp_path):
    """crazyswarm2's all.firmware_params, overridden per robot, written at connect and read
    back from each drone over cflib's param port."""
    path = _swarm_file(sitl, tmp_path, all={"firmware_params": {
        "stabilizer": {"controller": 2}, "locSrv": {"extPosStdDev": "1e-3"}}})
    document = yaml.safe_load(path.read_text())
    document["robots"]["leader"]["firmware_params"] = {"locSrv": {"extPosStdDev": 0.002}}
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    backend = CflibBackend(load_swarm_file(path), None, None, install_sigint=False)
    try:
        read = {link.entry.name: (link.read_param("stabilizer.controller"),
                                  link.read_param("locSrv.extPosStdDev"))
                for link in backend.links}
    finally:
        backend.close()
    assert read["leader"] == (2.0, pytest.approx(0.002))
    assert read["follower_2L"] == read["follower_3R"] == (2.0, pytest.approx(1e-3))
    tables = [d.params for d in sitl.server.drones]  # the simulated drones' own tables
    assert [t["stabilizer.controller"] for t in tables] == [2, 2, 2]


def test_an_unknown_firmware_param_is_refused_naming_it_before_any_is_written(sitl, tmp_path):
    scenario = load_scenario()
    names = [d.name for d in scenario.drones]
    path = _swarm_file(sitl, tmp_path, all={"firmware_params": {
        "stabilizer": {"controller": 2, "controler": 2}}})
    with pytest.raises(HardwareInputError) as err:
        fly_hardware(scenario, "paper", tmp_path / "out", path, _mock_bodies(names, START),
                     None, False, quiet=True)
    message = str(err.value)
    assert "firmware_params.stabilizer.controler: no such parameter" in message, message
    assert "\n" not in message
    assert [d.params["stabilizer.controller"] for d in sitl.server.drones] == [1, 1, 1]
    assert not any(d.arming_requests or d.flying for d in sitl.server.drones)
