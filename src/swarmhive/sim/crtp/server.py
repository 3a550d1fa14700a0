"""CRTP over UDP for a simulated swarm, stepped in lock-step with wall time.

One UDP socket per drone at `host:base_port + i` (cflib's UDP driver and CrazySim use 19850
and up). One background thread owns the world: it waits on every socket until the next
control tick, answers each datagram through that drone's `SimulatedCrazyflie`, and at every
tick hands the onboard setpoints to the world, steps it to the current wall-clock time and
sends the log data due. With `mocap_bridge` the server also feeds each drone's estimator the
world's motion capture, as a lab's mocap bridge streams extpos (valid frames only), so a
client with no motion capture of its own sees the estimator converge. The simulator clock is
`time.monotonic() - t0`, so the world runs at real time (if a step takes longer than a tick,
the next `step_to` catches up).

The world is anything with the `SimWorld` methods below (swarmhive.sim.world.World is one).
"""

from __future__ import annotations

import logging
import selectors
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Protocol, cast

import numpy as np

from swarmhive.config import FirmwareSpec
from swarmhive.mission.interface import MocapFrame
from swarmhive.sim.contact import DroneStatus
from swarmhive.sim.crtp.firmware import DroneState, SimulatedCrazyflie
from swarmhive.sim.onboard import LinkWatchdog

BASE_PORT = 19850  # cflib udpdriver._BASE_PORT
logger = logging.getLogger(__name__)


def uri_for(index: int, host: str = "127.0.0.1", base_port: int = BASE_PORT) -> str:
    return f"udp://{host}:{base_port + index}"


class SimWorld(Protocol):
    """What the server needs of a simulated world of N drones (arrays over drones)."""

    positions: np.ndarray  # (N, 3) m
    velocities: np.ndarray  # (N, 3) m/s
    quaternions: np.ndarray  # (N, 4) x, y, z, w

    def set_setpoints(self, modes, positions, velocities, accelerations, yaws) -> None: ...

    def step_to(self, t: float) -> None: ...

    def pop_mocap(self) -> list[MocapFrame]: ...


class CrtpServer:
    """Serve `world`'s N drones as Crazyflies on `host:base_port..base_port+N-1`.

    `step_s` is the control tick (s): the period at which onboard setpoints reach the world
    and log blocks are checked. Use as a context manager, or `start()` / `stop()`.
    Everything the world is touched with runs on the server thread or under `lock`.
    """

    def __init__(self, world: SimWorld, n_drones: int, host: str = "127.0.0.1",
                 base_port: int = BASE_PORT, step_s: float = 0.01,
                 vbat_v: float | list[float] = 4.0, t_start: float = 0.0,
                 firmware: FirmwareSpec | None = None, mocap_bridge: bool = False):
        self.world = world
        self.mocap_bridge = mocap_bridge
        self.host, self.base_port, self.step_s = host, base_port, step_s
        vbats = vbat_v if isinstance(vbat_v, list) else [vbat_v] * n_drones
        firmware = FirmwareSpec() if firmware is None else firmware
        self.drones = [SimulatedCrazyflie(f"cf{i}", vbat_v=vbats[i], firmware=firmware)
                       for i in range(n_drones)]
        self.watchdog = LinkWatchdog(firmware, n_drones)
        self.uris = [uri_for(i, host, base_port) for i in range(n_drones)]
        self.lock = threading.RLock()
        self._sockets: list[socket.socket | None] = []
        self._clients: list[tuple | None] = [None] * n_drones
        self._selector = selectors.DefaultSelector()
        self._mocap: deque[MocapFrame] = deque(maxlen=10_000)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.t_sim_start = t_start
        self.monotonic_at_start = 0.0  # time.monotonic() when the sim clock read t_start
        self.ticks = 0
        self.max_tick_gap_s = 0.0  # the longest wall time between two ticks (a starved loop)
        self.error: BaseException | None = None
        # Called on the server thread at the end of every tick, under `lock`, with the sim
        # time: where a harness publishes the world's motion capture and state.
        self.tick_listener: Callable[[float], None] | None = None

    # --- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> CrtpServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        for i in range(len(self.drones)):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self.host, self.base_port + i))
            sock.setblocking(False)
            self._sockets.append(sock)
            self._selector.register(sock, selectors.EVENT_READ, i)
        self.monotonic_at_start = time.monotonic()
        self._sync_states(self.t_sim_start)
        self._thread = threading.Thread(target=self._run, name="crtp-server", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for i in range(len(self._sockets)):
            self.drop_link(i)
        self._selector.close()

    def sim_time(self) -> float:
        """The simulator clock (s): wall time since start, offset by `t_start`."""
        return self.t_sim_start + time.monotonic() - self.monotonic_at_start

    def drop_link(self, index: int) -> None:
        """Close drone `index`'s socket, as if its radio went out of range; the drone keeps
        flying on what it was last told (its firmware watchdogs still run)."""
        sock = self._sockets[index]
        if sock is None:
            return
        try:
            self._selector.unregister(sock)
        except (KeyError, ValueError):
            pass
        sock.close()
        self._sockets[index] = None

    def pop_mocap(self) -> list[MocapFrame]:
        """Motion-capture frames the world produced since the last call (sim clock)."""
        frames = []
        while True:  # popleft alone is atomic: safe with more than one reader
            try:
                frames.append(self._mocap.popleft())
            except IndexError:
                return frames

    # --- the loop --------------------------------------------------------------------------
    def _run(self) -> None:
        next_tick = last_tick = self.sim_time()
        try:
            while not self._stop.is_set():
                timeout = max(0.0, next_tick - self.sim_time())
                for key, _ in self._selector.select(timeout):  # only sockets are registered
                    self._receive(cast(socket.socket, key.fileobj), key.data)
                if self.sim_time() >= next_tick:
                    now = self.sim_time()
                    if self.ticks:
                        self.max_tick_gap_s = max(self.max_tick_gap_s, now - last_tick)
                    last_tick = now
                    self._tick(now)
                    next_tick += self.step_s
                    if next_tick < self.sim_time():  # fell behind: skip, don't spin
                        next_tick = self.sim_time() + self.step_s
        except BaseException as err:  # surfaced to the test or harness through `error`
            logger.exception("CRTP server loop failed")
            self.error = err

    def _receive(self, sock: socket.socket, index: int) -> None:
        for _ in range(64):  # drain, bounded so one chatty client cannot starve the tick
            try:
                datagram, address = sock.recvfrom(64)
            except (BlockingIOError, OSError):
                return
            self._clients[index] = address
            with self.lock:
                replies = self.drones[index].handle(datagram, self.sim_time())
            for reply in replies:
                self._send(index, reply)

    def _send(self, index: int, datagram: bytes) -> None:
        sock, address = self._sockets[index], self._clients[index]
        if sock is None or address is None:
            return
        try:
            sock.sendto(datagram, address)
        except OSError:
            pass  # the client went away; cflib will notice on its side

    def _tick(self, t: float) -> None:
        with self.lock:
            setpoints = [drone.setpoint(t) for drone in self.drones]
            modes = np.array([s[0] for s in setpoints], dtype=int)
            positions = np.array([s[1] for s in setpoints], dtype=float)
            velocities = np.array([s[2] for s in setpoints], dtype=float)
            accelerations = np.array([s[3] for s in setpoints], dtype=float)
            yaws = np.array([s[4] for s in setpoints], dtype=float)
            # The onboard watchdog on streamed setpoints, the same model as the simulator's.
            age = np.array([drone.setpoint_age(t) for drone in self.drones])
            self.watchdog.heard(age <= self.step_s)
            status = getattr(self.world, "status", None)
            resting = (np.zeros(len(age), bool) if status is None
                       else np.asarray(status) != DroneStatus.FLYING)
            self.watchdog.apply(t, age, (modes, positions, velocities, accelerations, yaws),
                                resting)
            self.world.set_setpoints(modes, positions, velocities, accelerations, yaws)
            self.world.step_to(t)
            frames = self.world.pop_mocap()
            if self.mocap_bridge:
                for frame in frames:
                    for i in np.flatnonzero(frame.valid):
                        self.drones[i].external_position(frame.positions[i], frame.t_capture)
            self._mocap.extend(frames)
            self._sync_states(t)
            self.ticks += 1
            if self.tick_listener is not None:
                self.tick_listener(t)
            outgoing = [(i, p) for i, drone in enumerate(self.drones) for p in drone.log_packets(t)]
        for index, datagram in outgoing:
            self._send(index, datagram)

    def _sync_states(self, t: float) -> None:
        with self.lock:
            positions = np.array(self.world.positions, dtype=float)
            velocities = np.array(self.world.velocities, dtype=float)
            quaternions = np.array(self.world.quaternions, dtype=float)
            for i, drone in enumerate(self.drones):
                drone.update(t, DroneState(positions[i], velocities[i], quaternions[i]))
