"""The simulator's CRTP endpoint, flown by the real cflib library over loopback UDP."""

from __future__ import annotations

import struct
import time

import numpy as np
import pytest

cflib_crtp = pytest.importorskip("cflib.crtp")

from cflib.crazyflie import Crazyflie  # noqa: E402
from cflib.crazyflie.log import LogConfig  # noqa: E402
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie  # noqa: E402
from cflib.crazyflie.syncLogger import SyncLogger  # noqa: E402
from tests.hardware.conftest import START, free_base_port, time_bound  # noqa: E402

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.mission.interface import Mode  # noqa: E402
from swarmhive.sim.crtp import CrtpServer, SimulatedCrazyflie, wire  # noqa: E402
from swarmhive.sim.crtp.firmware import DroneState  # noqa: E402
from swarmhive.sim.world import World  # noqa: E402


@pytest.fixture(autouse=True)
def time_limit():
    """Bound every test here: fail after 20 s."""
    with time_bound(20.0):
        yield


@pytest.fixture
def served_world():
    scenario = load_scenario()
    world = World(scenario, np.random.default_rng(7), START, np.zeros(3))
    cflib_crtp.init_drivers()
    with CrtpServer(world, 3, base_port=free_base_port(3), vbat_v=[4.05, 3.95, 3.85]) as server:
        yield world, server
    assert server.error is None, f"server loop raised {server.error!r}"


def _wait_until(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


def test_cflib_connects_fully_and_reads_and_writes_params(served_world):
    world, server = served_world
    with SyncCrazyflie(server.uris[1], cf=Crazyflie()) as scf:
        scf.wait_for_params()
        assert scf.cf.platform.get_protocol_version() == wire.PROTOCOL_VERSION
        assert scf.cf.log.toc.get_element_by_complete_name("stateEstimate.z") is not None
        assert scf.cf.param.get_value("stabilizer.estimator") == "2"
        assert scf.cf.param.get_value("commander.enHighLevel") == "1"
        scf.cf.param.set_value("locSrv.extPosStdDev", "0.02")
        assert _wait_until(
            lambda: abs(server.drones[1].params["locSrv.extPosStdDev"] - 0.02) < 1e-7, 2.0)
        assert _wait_until(
            lambda: abs(float(scf.cf.param.get_value("locSrv.extPosStdDev")) - 0.02) < 1e-7, 2.0)


def test_log_block_streams_battery_and_position_at_its_period(served_world):
    world, server = served_world
    config = LogConfig(name="state", period_in_ms=50)
    for name in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "pm.vbat"):
        config.add_variable(name, "float")
    with SyncCrazyflie(server.uris[2], cf=Crazyflie()) as scf:
        samples = []
        with SyncLogger(scf, config) as logger:
            for timestamp, data, _ in logger:
                samples.append((timestamp, data))
                if len(samples) == 6:
                    break
    x, y = START[2, :2]
    for _, data in samples:
        assert data["pm.vbat"] == pytest.approx(3.85, abs=1e-6)
        assert data["stateEstimate.x"] == pytest.approx(x, abs=0.01)
        assert data["stateEstimate.y"] == pytest.approx(y, abs=0.01)
    periods_ms = np.diff([t for t, _ in samples])
    assert np.all(np.abs(periods_ms - 50) <= 15), f"log period {periods_ms} ms, expected 50"


def test_high_level_takeoff_and_land_move_the_simulated_drone(served_world):
    world, server = served_world
    with SyncCrazyflie(server.uris[0], cf=Crazyflie()) as scf:
        scf.cf.high_level_commander.takeoff(0.8, 1.0)
        assert _wait_until(lambda: world.positions[0, 2] > 0.7, 3.0), world.positions[0]
        assert np.linalg.norm(world.positions[0, :2] - START[0, :2]) < 0.05
        assert world.positions[1, 2] < 0.01, "the takeoff went to another drone"
        scf.cf.high_level_commander.land(0.0, 1.2)
        assert _wait_until(lambda: world.positions[0, 2] < 0.03, 3.0), world.positions[0]
        scf.cf.high_level_commander.stop()
        assert _wait_until(lambda: world.controller.modes[0] == Mode.IDLE, 1.0)


def test_full_state_setpoint_reaches_the_onboard_controller_in_si_units(served_world):
    world, server = served_world
    yaw = 0.7  # rad
    with SyncCrazyflie(server.uris[1], cf=Crazyflie()) as scf:
        scf.cf.commander.send_full_state_setpoint(
            [-3.4, 0.4, 0.5], [0.1, -0.2, 0.3], [0.0, 0.0, 0.5],
            [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)], 0.0, 0.0, 0.0)
        assert _wait_until(lambda: server.drones[1].source == "low", 1.0)
        mode, position, velocity, acceleration, yaw_sp = server.drones[1].setpoint(0.0)
        assert mode == Mode.FULL_STATE
        np.testing.assert_allclose(position, [-3.4, 0.4, 0.5], atol=1e-3)  # mm on the wire
        np.testing.assert_allclose(velocity, [0.1, -0.2, 0.3], atol=1e-3)
        assert yaw_sp == pytest.approx(yaw, abs=5e-3)  # 9-bit quaternion compression
        scf.cf.commander.send_position_setpoint(-3.4, 0.4, 0.6, 90.0)  # yaw in degrees
        assert _wait_until(lambda: server.drones[1].low.mode == Mode.POSITION, 1.0)
        assert server.drones[1].low.yaw == pytest.approx(np.pi / 2, abs=1e-6)
        assert _wait_until(lambda: world.positions[1, 2] > 0.3, 3.0)
        scf.cf.supervisor.send_emergency_stop()
        assert _wait_until(lambda: server.drones[1].locked, 1.0)
        assert server.drones[1].setpoint(0.0)[0] == Mode.CUT


def _extpos_packet(position) -> bytes:
    return wire.packet(wire.PORT_LOCALIZATION, wire.LOC_CH_POSITION, struct.pack("<fff", *position))


def test_kalman_variances_converge_only_while_extpos_arrives():
    drone = SimulatedCrazyflie("cf")
    state = DroneState(np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    for k in range(100):  # 1 s at 100 Hz without motion capture
        drone.update(k * 0.01, state)
    assert drone.variance[0] > 1e3, "no measurement: the x variance stays at its prior"
    for k in range(100, 200):  # 1 s with extpos at 100 Hz
        drone.handle(_extpos_packet([0.0, 0.0, 0.0]), k * 0.01)
        drone.update(k * 0.01, state)
    std_m = float(np.sqrt(drone.variance.max()))
    assert std_m < 0.02, f"position std {std_m} m after 1 s of extpos (expected ~0.01)"


def test_commander_watchdog_stops_motors_two_seconds_after_the_last_setpoint():
    drone = SimulatedCrazyflie("cf")
    state = DroneState(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    drone.handle(wire.packet(wire.PORT_COMMANDER_GENERIC, 0,
                             struct.pack("<Bffff", wire.SETPOINT_POSITION, 0, 0, 1, 0)), 0.0)
    drone.update(1.9, state)
    assert drone.setpoint(1.9)[0] == Mode.POSITION
    drone.update(2.1, state)
    assert drone.setpoint(2.1)[0] == Mode.IDLE
