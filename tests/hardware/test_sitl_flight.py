"""The whole `--backend cflib` path in the loop: real cflib over UDP to the simulator, its
motion capture streamed to the drones as extpose, the leader's camera node rendering, tracking
and publishing over ZeroMQ, and the ground station flying the mission to a landing."""

from __future__ import annotations

import json
import threading
import time
from importlib import resources

import jsonschema
import numpy as np
import pytest

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.camera_node import CameraNode, DetectionReceiver  # noqa: E402
from swarmhive.hardware.cflib_backend import CflibBackend  # noqa: E402
from swarmhive.hardware.cli import run_hardware_trial  # noqa: E402
from swarmhive.hardware.swarm_file import parse_swarm  # noqa: E402
from swarmhive.sim.crtp.sitl import SitlSimulator  # noqa: E402
from swarmhive.sim.world import DroneStatus  # noqa: E402
from tests.hardware.conftest import free_base_port, free_tcp_port  # noqa: E402

START = np.array([[-2.5, 0.0, 0.0], [-2.5, 0.4, 0.0], [-2.5, -0.4, 0.0]])  # m, 2.5 m behind
# On the pad: within its radius (0.40 m, scenario). Landing precision is the mission's tests'
# business; here the loop runs in real time on a loaded 2-core machine, and one run in ~8 under
# load landed 0.15-0.28 m off its slot (typically 1-2 cm).
ON_PAD_M = 0.40


def _schema() -> dict:
    """The trial.json contract shipped in the package."""
    return json.loads(resources.files("swarmhive.schemas").joinpath("trial.schema.json")
                      .read_text())


def test_sitl_mission_over_cflib_lands_every_drone_on_its_slot(tmp_path):
    scenario = load_scenario()  # the paper's static platform
    sim = SitlSimulator(scenario, seed=3, start_positions=START, base_port=free_base_port(3))
    with sim:
        address = f"tcp://127.0.0.1:{free_tcp_port()}"
        receiver = DetectionReceiver(address)
        stop = threading.Event()
        node = CameraNode.from_scenario(scenario, sim.camera_frames(), address)
        camera = threading.Thread(target=node.run, kwargs={"should_stop": stop.is_set},
                                  daemon=True)
        camera.start()
        try:
            backend = CflibBackend(parse_swarm(sim.crazyflies_document()), sim.pose_source(),
                                   receiver, install_sigint=False,
                                   t0_monotonic=sim.clock_origin_monotonic)
            backend.prepare(timeout_s=5.0)
            record = run_hardware_trial(backend, scenario, "paper", tmp_path, seed=3)
        finally:
            stop.set()
            camera.join(timeout=2.0)
            node.close()
            receiver.close()
        world = sim.world
        deadline = time.monotonic() + 1.0  # cut drones drop the last centimetres onto the pad
        while time.monotonic() < deadline:
            with sim.server.lock:
                status = world.status.copy()
                touchdown = world.touchdown_xy.copy()
            if np.all(status == DroneStatus.LANDED_PAD):
                break
            time.sleep(0.02)
    context = {k: record[k] for k in ("phases", "drones", "safety_events")}
    assert record["outcome"] == "landed", context
    assert all(d["landed"] for d in record["drones"])
    assert np.all(status == DroneStatus.LANDED_PAD), f"simulator says {status}"
    slots = np.array([d["slot_xy"] for d in record["drones"]])
    errors = np.linalg.norm(touchdown - slots, axis=1)
    assert np.all(errors < ON_PAD_M), f"landing errors {errors} m"
    assert node.detections_sent > 10, "the tag was tracked through the camera node"
    # A normal landing leaves every drone flyable: motors stopped, not emergency-locked (a
    # lab would otherwise power-cycle the swarm after every trial).
    assert not any(d.locked for d in sim.server.drones), "touchdown must not lock a drone"
    assert not any(d.flying for d in sim.server.drones), "every drone's motors stopped"
    written = json.loads((tmp_path / "trial.json").read_text())
    assert written["outcome"] == "landed" and written["backend"] == "cflib"
    jsonschema.validate(written, _schema())
