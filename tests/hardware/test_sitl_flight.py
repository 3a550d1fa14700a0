"""The whole `--backend cflib` path in the loop: real cflib over UDP to the simulated world in
its own process, its motion capture received over ZeroMQ and streamed to the drones as
extpose, the leader's camera node (its own process) rendering, tracking and publishing over
ZeroMQ, and the ground station flying the mission to a landing."""

from __future__ import annotations

import json
import os
import subprocess
import time
from importlib import resources

import jsonschema
import numpy as np
import pytest

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.camera_node import DetectionReceiver  # noqa: E402
from swarmhive.hardware.cflib_backend import CflibBackend  # noqa: E402
from swarmhive.hardware.cli import run_hardware_trial  # noqa: E402
from swarmhive.hardware.mocap_zmq import ZmqPoseSource  # noqa: E402
from swarmhive.hardware.swarm_file import parse_swarm  # noqa: E402
from swarmhive.sitl import SitlProcesses  # noqa: E402
from tests.hardware.conftest import free_base_port, time_bound  # noqa: E402

START = np.array([[-2.5, 0.0, 0.0], [-2.5, 0.4, 0.0], [-2.5, -0.4, 0.0]])  # m, 2.5 m behind
# On the pad: within its radius (0.40 m, scenario). Landing precision is the mission's tests'
# business; here the loop runs in real time on a loaded 2-core machine, and one run in ~8 under
# load landed 0.15-0.28 m off its slot (typically 1-2 cm).
ON_PAD_M = 0.40


def _schema() -> dict:
    """The trial.json contract shipped in the package."""
    return json.loads(resources.files("swarmhive.schemas").joinpath("trial.schema.json")
                      .read_text())


@pytest.fixture
def time_limit():
    """This flight starts two interpreters (the world, the camera) before it flies: 60 s."""
    with time_bound(60.0):
        yield


def _fly_sitl(out, freeze_ground_station_s: float = 0.0) -> tuple[dict, dict]:
    """One paper mission over cflib against the world and camera processes; optionally the
    ground station's whole process frozen (SIGSTOP) for a while in flight. Returns the trial
    record and the world's report after the cut drones settled."""
    scenario = load_scenario()  # the paper's static platform
    sitl = SitlProcesses(scenario, seed=3, start_positions=START, base_port=free_base_port(3))
    with sitl:
        swarm = parse_swarm(sitl.crazyflies_document())
        poses = ZmqPoseSource(sitl.mocap_address, [d.rigid_body for d in swarm.drones])
        receiver = DetectionReceiver(sitl.camera_address)
        freezer = None
        try:
            backend = CflibBackend(swarm, poses, receiver, install_sigint=False,
                                   t0_monotonic=sitl.clock_origin_monotonic)
            backend.prepare(timeout_s=10.0)
            if freeze_ground_station_s > 0:  # a real freeze of this process, from outside it
                freezer = subprocess.Popen(
                    ["sh", "-c", f"sleep 4; kill -STOP {os.getpid()}; "
                                 f"sleep {freeze_ground_station_s}; kill -CONT {os.getpid()}"])
            record = run_hardware_trial(backend, scenario, "paper", out, seed=3)
        finally:
            if freezer is not None:
                freezer.wait(timeout=10)
            receiver.close()
            poses.close()
        deadline = time.monotonic() + 1.0  # cut drones drop the last centimetres onto the pad
        while True:
            truth = sitl.report()
            if all(s == "LANDED_PAD" for s in truth["status"]) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
    assert truth["server_error"] is None, truth["server_error"]
    return record, truth


def _assert_landed_flyable(record: dict, truth: dict, out) -> None:
    context = {"outcome": record["outcome"], "overruns": record["tick_overruns"],
               "safety": record["safety_events"],
               "phases": [f"{p['phase']}: {p['reason']}" for p in record["phases"]][-4:],
               "world": truth["status"],
               "world_positions": np.round(truth["positions"], 3).tolist()}
    assert record["outcome"] == "landed", context
    assert all(d["landed"] for d in record["drones"])
    assert truth["status"] == ["LANDED_PAD"] * 3, f"simulator says {truth['status']}"
    slots = np.array([d["slot_xy"] for d in record["drones"]])
    errors = np.linalg.norm(np.array(truth["touchdown_xy"]) - slots, axis=1)
    assert np.all(errors < ON_PAD_M), f"landing errors {errors} m"
    assert truth["detections_sent"] > 10, "the tag was tracked through the camera node"
    if os.geteuid() == 0:  # where the OS lets it: the world first, then the leader's camera
        assert (truth["niceness"], truth["camera_niceness"]) == (-10, -5)
    # A normal landing leaves every drone flyable: motors stopped, not emergency-locked (a
    # lab would otherwise power-cycle the swarm after every trial).
    assert not any(truth["locked"]), "touchdown must not lock a drone"
    assert not any(truth["flying"]), "every drone's motors stopped"
    written = json.loads((out / "trial.json").read_text())
    assert written["outcome"] == "landed" and written["backend"] == "cflib"
    jsonschema.validate(written, _schema())


def test_sitl_mission_over_cflib_lands_every_drone_on_its_slot(tmp_path):
    record, truth = _fly_sitl(tmp_path)
    _assert_landed_flyable(record, truth, tmp_path)


def test_sitl_mission_lands_after_the_ground_station_froze_for_0_4_s(tmp_path):
    """The whole ground-station process stopped for 0.4 s in flight: the drones hold on
    their last setpoint (the stock watchdog levels out only after 0.5 s), motion capture keeps
    streaming in the world's process, and the loop re-anchors and lands."""
    record, truth = _fly_sitl(tmp_path, freeze_ground_station_s=0.4)
    _assert_landed_flyable(record, truth, tmp_path)
    assert record["tick_overruns"] >= 1, "the freeze was seen as a late tick"
