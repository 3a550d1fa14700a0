"""Two trials in a row on the same simulated Crazyflies and the same cflib links, as a lab flies
them: no restart of the drones, no power cycle, no reconnect. Mission 1 lands on the pad; the
operator waits until the supervisors have disarmed the drones (what makes a landed Crazyflie
safe to handle); the swarm flies itself back to its start positions (`fly_to_start`);
mission 2 flies from there. The drones require arming (a Crazyflie 2.1 Brushless), so every
flight must arm them again, and the supervisor bits are read through cflib after each landing."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from rich.console import Console  # noqa: E402

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.hardware.camera_node import DetectionReceiver  # noqa: E402
from swarmhive.hardware.cflib_backend import CflibBackend  # noqa: E402
from swarmhive.hardware.cli import run_hardware_trial  # noqa: E402
from swarmhive.hardware.mocap_zmq import ZmqPoseSource  # noqa: E402
from swarmhive.hardware.status import FlightStatusLine  # noqa: E402
from swarmhive.hardware.swarm_file import parse_swarm  # noqa: E402
from swarmhive.sitl import SitlProcesses  # noqa: E402
from tests.hardware.conftest import free_base_port, time_bound  # noqa: E402
from tests.hardware.sitl_truth import wait_at_rest  # noqa: E402

START = np.array([[-2.5, 0.0, 0.0], [-2.5, 0.4, 0.0], [-2.5, -0.4, 0.0]])  # m
# cflib.crazyflie.supervisor's bit positions
BIT_CAN_BE_ARMED, BIT_IS_ARMED, BIT_IS_LOCKED = 1 << 0, 1 << 1, 1 << 6
# The supervisor disarms 2 s (is-flying hysteresis) + 3 s (landing timeout) after the motors
# stop; a margin for a loaded machine.
DISARM_WAIT_S = 9.0


@pytest.fixture
def time_limit():
    """Two interpreters started, two missions and the flight back between them."""
    with time_bound(90.0):
        yield


def _bitfields(backend: CflibBackend) -> list[int]:
    """Each drone's supervisor state, asked over cflib (the supervisor port), as a lab does."""
    return [link.cf.supervisor.read_bitfield() for link in backend.links]



def _assert_landed(record: dict, truth: dict, which: str) -> None:
    context = {"mission": which, "outcome": record["outcome"],
               "safety": record["safety_events"],
               "phases": [f"{p['phase']}: {p['reason']}" for p in record["phases"]][-4:]}
    assert record["outcome"] == "landed", context
    assert truth["status"] == ["LANDED_PAD"] * 3, f"{which}: simulator says {truth['status']}"
    assert not any(truth["locked"]) and not any(truth["flying"]), which
    assert truth["server_error"] is None, truth["server_error"]


def test_two_missions_in_a_row_on_the_same_drones_and_links(tmp_path):
    for folder in ("1", "2"):
        (tmp_path / folder).mkdir()
    base = load_scenario()
    scenario = base.model_copy(update={"firmware": base.firmware.model_copy(
        update={"motors_require_arming": True})})
    sitl = SitlProcesses(scenario, seed=3, start_positions=START, base_port=free_base_port(3))
    with sitl:
        swarm = parse_swarm(sitl.crazyflies_document())
        poses = ZmqPoseSource(sitl.mocap_address, [d.rigid_body for d in swarm.drones])
        receiver = DetectionReceiver(sitl.camera_address)
        backend = CflibBackend(swarm, poses, receiver, install_sigint=False,
                               t0_monotonic=sitl.clock_origin_monotonic)
        screen = io.StringIO()
        status = FlightStatusLine(backend.batteries,
                                  Console(file=screen, force_terminal=True, width=200))
        try:
            boot = _bitfields(backend)
            assert all(b & BIT_CAN_BE_ARMED and not b & BIT_IS_ARMED for b in boot), \
                f"a drone that requires arming waits, disarmed, at boot: {boot}"
            backend.prepare()
            first = run_hardware_trial(backend, scenario, "paper", tmp_path / "1", seed=3,
                                       sinks=[status], keep_open=True)
            status.stop()
            _assert_landed(first, wait_at_rest(sitl), "mission 1")
            assert not any(b & BIT_IS_LOCKED for b in _bitfields(backend)), \
                "a normal landing must not lock the supervisor"
            deadline = time.monotonic() + DISARM_WAIT_S
            while any(b & BIT_IS_ARMED for b in _bitfields(backend)):
                assert time.monotonic() < deadline, "the supervisor never disarmed after landing"
                time.sleep(0.2)

            backend.fly_to_start()  # arms again, takes off from the pad, lands at START
            back = wait_at_rest(sitl, "LANDED_FLOOR")
            assert back["status"] == ["LANDED_FLOOR"] * 3, back["status"]
            assert np.all(np.linalg.norm(np.array(back["positions"])[:, :2] - START[:, :2],
                                         axis=1) < 0.15), back["positions"]

            backend.prepare()
            second = run_hardware_trial(backend, scenario, "paper", tmp_path / "2", seed=3,
                                        keep_open=True)
            _assert_landed(second, wait_at_rest(sitl), "mission 2")
            assert not any(b & BIT_IS_LOCKED for b in _bitfields(backend))
        finally:
            status.stop()
            backend.close()
            receiver.close()
    assert second["safety_events"] == [], "each flight has its own safety record"
    assert second["link_drops"] == [0, 0, 0]
    assert all(3.5 < v <= 4.2 for v in second["battery_min_v"]), second["battery_min_v"]
    # The live status line was refreshed a few times a second through mission 1, with the
    # phases it flew, the tag's age and the batteries; mission 2 flew without one.
    shown = screen.getvalue()
    assert status.renders >= 2 * first["sim_time_s"], (status.renders, first["sim_time_s"])
    for expected in ("takeoff", "descend", "tag 0.", "to slot: leader", "battery 4.00"):
        assert expected in shown, expected
