"""The generic commander's setpoints, packed by cflib's own Commander and flown by the simulated
firmware in the simulated world, packet by packet (no network, simulated time)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("cflib")

from cflib.crazyflie.commander import Commander  # noqa: E402

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.mission.interface import Mode  # noqa: E402
from swarmhive.sim.crtp import SimulatedCrazyflie, commander, wire  # noqa: E402
from swarmhive.sim.crtp.firmware import DroneState  # noqa: E402
from swarmhive.sim.world import World  # noqa: E402

START = np.array([[-3.0, 0.0, 0.0], [-3.4, 0.4, 0.0], [-3.4, -0.4, 0.0]])  # m, on the floor


class _Radio:
    """The end of cflib's link that its Commander writes to: each packet kept as the datagram
    the radio would carry (header byte, then data)."""

    def __init__(self, protocol_version: int = wire.PROTOCOL_VERSION):
        self.sent: list[bytes] = []
        self._version = protocol_version

        class _Platform:
            def get_protocol_version(inner):
                return self._version

        self.platform = _Platform()

    def send_packet(self, pk) -> None:
        self.sent.append(bytes([pk.get_header()]) + bytes(pk.data))

    def pop(self) -> bytes:
        (datagram,) = self.sent
        self.sent.clear()
        return datagram


class _Rig:
    """Drone 0 of the paper's swarm flown by its simulated firmware at 100 Hz; the others idle.
    `send(method, *args)` calls cflib's Commander; `run(seconds, resend)` steps the world,
    repeating the last packet every tick when `resend` (as a script streaming setpoints)."""

    def __init__(self, yaw0: float = 0.0, protocol_version: int = wire.PROTOCOL_VERSION):
        scenario = load_scenario()
        self.world = World(scenario, np.random.default_rng(1), START, np.array([yaw0, 0, 0]))
        self.drone = SimulatedCrazyflie("cf0", firmware=scenario.firmware)
        self.radio = _Radio(protocol_version)
        self.commander = Commander(self.radio)
        self.t = 0.0
        self.last: bytes = b""
        self.replies: list[bytes] = []
        self._sync()

    def _sync(self) -> None:
        w = self.world
        self.drone.update(self.t, DroneState(w.positions[0].copy(), w.velocities[0].copy(),
                                             w.quaternions[0].copy()))

    def send(self, method: str, *args) -> None:
        getattr(self.commander, method)(*args)
        self.last = self.radio.pop()
        self.replies += self.drone.handle(self.last, self.t)

    def run(self, seconds: float, resend: bool = True) -> None:
        for _ in range(int(round(seconds / 0.01))):
            if resend and self.last:
                self.replies += self.drone.handle(self.last, self.t)
            mode, p, v, a, yaw = self.drone.setpoint(self.t)
            idle = np.full(2, int(Mode.IDLE))
            self.world.set_setpoints(np.r_[int(mode), idle], np.vstack([p, START[1:]]),
                                     np.vstack([v, np.zeros((2, 3))]),
                                     np.vstack([a, np.zeros((2, 3))]), np.r_[yaw, 0.0, 0.0])
            self.t += 0.01
            self.world.step_to(self.t)
            self._sync()

    @property
    def position(self) -> np.ndarray:
        return self.world.positions[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.world.velocities[0].copy()

    @property
    def yaw(self) -> float:
        return wire.yaw_from_quaternion(*self.world.quaternions[0])


def _climb(rig: _Rig, height_m: float = 0.5) -> None:
    """Take off with hover setpoints to `height_m` and settle."""
    rig.send("send_hover_setpoint", 0.0, 0.0, 0.0, height_m)
    rig.run(3.0)


def test_velocity_world_setpoint_tracks_the_velocity_not_a_position():
    rig = _Rig()
    rig.send("send_velocity_world_setpoint", 0.0, 0.0, 0.4, 0.0)
    rig.run(1.0)
    rig.send("send_velocity_world_setpoint", 0.5, -0.2, 0.0, 0.0)
    rig.run(1.5)
    z_start, x_start = rig.position[2], rig.position[0]
    rig.run(1.0)
    np.testing.assert_allclose(rig.velocity, [0.5, -0.2, 0.0], atol=0.03)
    assert rig.position[0] - x_start == pytest.approx(0.5, abs=0.03), "1 s at 0.5 m/s"
    assert z_start > 0.3, "it climbed on the vertical velocity"
    assert abs(rig.position[2] - z_start) < 0.02, "zero vertical velocity holds the height"


def test_hover_setpoint_velocity_is_in_the_body_frame_and_holds_the_absolute_height():
    rig = _Rig(yaw0=math.pi / 2)  # facing +y
    _climb(rig, 0.6)
    rig.send("send_hover_setpoint", 0.3, 0.0, 0.0, 0.6)
    rig.run(2.0)
    np.testing.assert_allclose(rig.velocity[:2], [0.0, 0.3], atol=0.03)  # forward is +y
    assert rig.position[2] == pytest.approx(0.6, abs=0.02)


def test_yaw_rate_turns_the_drone_at_the_rate_asked_counter_clockwise_positive():
    rig = _Rig()
    _climb(rig)
    yaw0 = rig.yaw
    rig.send("send_hover_setpoint", 0.0, 0.0, 45.0, 0.5)  # deg/s, as MotionCommander's left
    rig.run(1.0)
    yaw1 = rig.yaw
    rig.run(1.0)
    assert math.degrees(rig.yaw - yaw1) == pytest.approx(45.0, abs=3.0), "deg in the 2nd s"
    assert math.degrees(rig.drone.yaw_target - yaw0) == pytest.approx(90.0, abs=1.0)
    rig.send("send_hover_setpoint", 0.0, 0.0, 0.0, 0.5)
    rig.run(1.5)
    assert math.degrees(rig.yaw - yaw0) == pytest.approx(90.0, abs=2.0), "rate 0 holds"


def test_legacy_types_carry_the_yaw_rate_negated_and_fly_the_same():
    for method, args in (("send_hover_setpoint", (0.1, 0.2, 30.0, 0.5)),
                         ("send_velocity_world_setpoint", (0.1, 0.2, 0.3, 30.0)),
                         ("send_zdistance_setpoint", (2.0, 3.0, 30.0, 0.5))):
        decoded = []
        for version in (wire.PROTOCOL_VERSION, 8):
            radio = _Radio(version)
            with pytest.warns(DeprecationWarning) if version == 8 else _nothing():
                getattr(Commander(radio), method)(*args)
            decoded.append(commander.decode(radio.pop()[1:]))
        new, legacy = decoded
        assert new.kind != legacy.kind
        assert new.mode == legacy.mode and new.yaw_rate == pytest.approx(math.radians(30))
        assert legacy.yaw_rate == pytest.approx(new.yaw_rate)
        np.testing.assert_allclose(legacy.velocity, new.velocity)


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_zdistance_tilts_as_the_firmware_reads_roll_and_pitch():
    """Pitch up (the firmware's sign) pushes the drone backwards, roll right to -y."""
    rig = _Rig()
    _climb(rig)
    v0 = rig.velocity
    rig.send("send_zdistance_setpoint", 0.0, 5.0, 0.0, 0.5)
    rig.run(0.5)
    ax, ay = (rig.velocity[:2] - v0[:2]) / 0.5
    expected = 9.81 * math.tan(math.radians(5.0))
    assert ax == pytest.approx(-expected, rel=0.3) and abs(ay) < 0.2
    assert rig.position[2] == pytest.approx(0.5, abs=0.03), "the height is held"
    rig = _Rig()
    _climb(rig)
    rig.send("send_zdistance_setpoint", 5.0, 0.0, 0.0, 0.5)
    rig.run(0.5)
    assert rig.velocity[1] / 0.5 == pytest.approx(-expected, rel=0.3)


def test_position_full_state_and_stop_still_fly_as_before():
    rig = _Rig()
    rig.send("send_position_setpoint", -3.0, 0.3, 0.5, 0.0)
    rig.run(4.0)
    np.testing.assert_allclose(rig.position, [-3.0, 0.3, 0.5], atol=0.03)
    rig.send("send_stop_setpoint")
    assert rig.drone.source == "off"
    rig.run(1.0, resend=False)
    assert rig.position[2] < 0.05, "the stop setpoint cut the motors"


def test_notify_setpoint_stop_after_hover_holds_where_the_drone_is():
    rig = _Rig()
    _climb(rig)
    rig.send("send_hover_setpoint", 0.4, 0.0, 0.0, 0.5)
    rig.run(1.0)
    rig.send("send_notify_setpoint_stop")
    held_x = rig.position[0]
    rig.run(3.0, resend=False)  # well past the commander watchdog
    assert rig.drone.source == "high"
    np.testing.assert_allclose(rig.position, [held_x, START[0, 1], 0.5], atol=0.06)


@pytest.mark.parametrize("method,args,kind", [
    ("send_setpoint_manual", (0.0, 0.0, 0.0, 50.0, False), "manual"),
    ("send_setpoint", (0.0, 0.0, 0.0, 40000), "rpyt")])
def test_raw_thrust_setpoints_stop_the_motors_and_say_so_once(method, args, kind):
    rig = _Rig()
    _climb(rig)
    rig.replies.clear()
    rig.send(method, *args)
    rig.run(1.0)
    assert rig.drone.source == "off" and rig.position[2] < 0.05, "never flown on a guess"
    assert rig.drone.refused[kind] == 101  # the first and 100 repeats, each counted
    console = b"".join(r[1:] for r in rig.replies
                       if wire.split_header(r[0])[0] == wire.PORT_CONSOLE)
    assert b"not simulated" in console and console.count(b"SIM:") == 1


def test_unknown_types_and_wrong_lengths_stop_the_motors_as_the_firmware_does():
    rig = _Rig()
    _climb(rig)
    rig.drone.handle(wire.packet(wire.PORT_COMMANDER_GENERIC, 0, bytes([12, 1, 2])), rig.t)
    assert rig.drone.source == "off" and rig.drone.refused["type 12"] == 1
    _climb(rig)
    short_hover = wire.packet(wire.PORT_COMMANDER_GENERIC, 0,
                              bytes([wire.SETPOINT_HOVER]) + bytes(12))
    replies = rig.drone.handle(short_hover, rig.t)
    assert rig.drone.source == "off" and rig.drone.refused["hover"] == 1
    assert b"12 bytes" in b"".join(r[1:] for r in replies)
