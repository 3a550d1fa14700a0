"""`swarmhive fly --backend cflib --dry-run` (fly_hardware) against the simulator's drones."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

zmq = pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.cli import HardwareInputError, fly_hardware  # noqa: E402
from tests.hardware.conftest import START, CameraHeartbeats  # noqa: E402


def _mock_bodies(names, positions) -> str:
    return "mock:" + ";".join(f"{n}({p[0]},{p[1]},{p[2]},1,0,0,0)"
                              for n, p in zip(names, positions, strict=True))


def _swarm_file(sitl, tmp_path):
    document = sitl.crazyflies_document()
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
    assert not any(d.armed or d.flying for d in sitl.server.drones)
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
