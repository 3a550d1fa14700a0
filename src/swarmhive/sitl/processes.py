"""The simulated world and the leader's camera, each in its own process.

    with SitlProcesses(scenario, seed=3, start_positions=START) as sitl:
        swarm = parse_swarm(sitl.crazyflies_document())
        poses = ZmqPoseSource(sitl.mocap_address, [d.rigid_body for d in swarm.drones])
        receiver = DetectionReceiver(sitl.camera_address)
        backend = CflibBackend(swarm, poses, receiver,
                               t0_monotonic=sitl.clock_origin_monotonic)
        ... fly ...
        truth = sitl.report()   # the world's own view: status, touchdown points, locks

The world process steps the World in real time and serves its drones as Crazyflies over UDP
(`sim.crtp.sitl.SitlSimulator`); it publishes its motion capture on ZeroMQ
(`mission.mocap_stream`: the drones' bodies and the robot's, `PLATFORM_BODY`, which only a
lab's scorer subscribes to) and, at the camera's frame rate, the leader's and the platform's
state. The camera process renders the leader's view from that state and runs the camera node
(`hardware.camera_node.CameraNode`, the code the leader's Pi runs), publishing detections on
ZeroMQ. The ground station reaches both only through these transports, as it reaches a lab,
so a ground station starved of CPU (or frozen) cannot silence the motion capture or slow
the world's clock: each process has its own interpreter, and both are raised in priority where
the OS allows (the world first, then the camera), as a lab's own computers would not share a
CPU with the ground station.

Each child ends when its control pipe closes, so a parent that dies takes them with it.
"""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from swarmhive.config import Scenario
from swarmhive.sim.crtp.server import BASE_PORT, uri_for
from swarmhive.sim.crtp.sitl import crazyflies_document

_SPAWN = multiprocessing.get_context("spawn")  # no inherited threads or sockets
_START_TIMEOUT_S = 60.0  # a cold interpreter importing numpy, OpenCV and AprilTag, loaded


# The robot's rigid body on the world's motion-capture stream, as a lab tracks its robot: the
# body's origin where its markers are (on the chassis, behind and below the pad centre), so a
# scorer must apply the swarm file's pad offset to find the pad.
PLATFORM_BODY = "robot"
_BODY_BEHIND_PAD_M = 0.10


def platform_body_offset(scenario: Scenario) -> np.ndarray:
    """(3,) m: the pad centre (on its surface) in the robot body's frame."""
    return np.array([_BODY_BEHIND_PAD_M, 0.0, scenario.ground_station.pad.height_m])


class SitlError(RuntimeError):
    """A simulator process failed to start or died (one line)."""


@dataclass(frozen=True)
class WorldArgs:
    """What the world process is built from (pickled to it)."""

    scenario: Scenario
    seed: int
    start_positions: np.ndarray
    start_yaws: np.ndarray | None
    host: str
    base_port: int
    vbat_v: float | list[float]
    camera_fps: float
    mocap_bridge: bool = False


@dataclass
class SitlProcesses:
    """`scenario`'s swarm resting at `start_positions` (N, 3) m, served on `host:base_port+i`;
    `camera=False` leaves the leader's camera out; `mocap_bridge=True` has the world stream
    each drone's motion capture to its estimator, as a lab's mocap bridge does (a swarm for
    other tools, whose scripts send no extpos of their own)."""

    scenario: Scenario
    seed: int
    start_positions: np.ndarray
    start_yaws: np.ndarray | None = None
    host: str = "127.0.0.1"
    base_port: int = BASE_PORT
    vbat_v: float | list[float] = 4.0
    camera: bool = True
    mocap_bridge: bool = False
    mocap_address: str = field(init=False, default="")
    camera_address: str = field(init=False, default="")
    clock_origin_monotonic: float = field(init=False, default=0.0)
    _children: list[tuple[Any, Connection]] = field(init=False, default_factory=list)

    @property
    def uris(self) -> list[str]:
        return [uri_for(i, self.host, self.base_port) for i in range(len(self.scenario.drones))]

    def crazyflies_document(self) -> dict:
        """A crazyflies.yaml document (as parsed YAML) naming the simulated drones, and the
        robot's rigid body the world streams (`platform:`, for the lab's scorer)."""
        document = crazyflies_document(self.scenario, self.uris, self.start_positions)
        document["platform"] = {"rigid_body": PLATFORM_BODY,
                                "pad_offset_m": platform_body_offset(self.scenario).tolist(),
                                "yaw_offset_rad": 0.0}
        return document

    # --- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> SitlProcesses:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        args = WorldArgs(self.scenario, self.seed, np.asarray(self.start_positions, float),
                         self.start_yaws, self.host, self.base_port, self.vbat_v,
                         self.scenario.camera.fps, self.mocap_bridge)
        try:
            ready = self._spawn("swarmhive-sitl-world", _world_main, args)
            self.mocap_address = ready["mocap_address"]
            self.clock_origin_monotonic = ready["clock_origin_monotonic"]
            if self.camera:
                ready = self._spawn("swarmhive-sitl-camera", _camera_main, self.scenario,
                                    self.seed, ready["state_address"], self.host)
                self.camera_address = ready["camera_address"]
        except BaseException:
            self.stop()
            raise

    def _spawn(self, name: str, target, *args) -> dict:
        parent_end, child_end = _SPAWN.Pipe()
        process = _SPAWN.Process(target=target, args=(child_end, *args), name=name,
                                 daemon=True)
        process.start()
        child_end.close()
        self._children.append((process, parent_end))
        if not parent_end.poll(_START_TIMEOUT_S):
            raise SitlError(f"{name} did not start within {_START_TIMEOUT_S:g} s")
        try:
            status, payload = parent_end.recv()
        except EOFError:
            raise SitlError(f"{name} exited while starting (code {process.exitcode})") from None
        if status != "ready":
            raise SitlError(f"{name}: {payload}")
        return payload

    def report(self) -> dict:
        """The world's truth now (and the camera's counters): see `_world_report`."""
        merged: dict = {}
        for process, pipe in self._children:
            try:
                pipe.send("report")
                if not pipe.poll(5.0):
                    raise SitlError(f"{process.name} did not answer within 5 s")
                merged.update(pipe.recv())
            except (EOFError, BrokenPipeError, ConnectionResetError):
                raise SitlError(f"{process.name} died (code {process.exitcode})") from None
        return merged

    def stop(self) -> None:
        """Stop the camera, then the world; a child that does not stop within 5 s is
        terminated."""
        for process, pipe in reversed(self._children):
            try:
                pipe.send("stop")
            except (BrokenPipeError, OSError):
                pass
            pipe.close()
            process.join(timeout=5.0)
            if process.is_alive():
                process.terminate()
                process.join(timeout=2.0)
        self._children.clear()


# --- the world process ---------------------------------------------------------------------
class _WorldPublisher:
    """On every server tick: the world's new motion-capture frames on one PUB socket; the
    leader's and platform's state at the camera's frame rate on another."""

    def __init__(self, sim, context, host: str, camera_fps: float, seed: int = 0):
        import zmq

        self._sim = sim
        # the swarm file's rigid bodies: the drones', then the robot's
        self._names = [*(d.name for d in sim.scenario.drones), PLATFORM_BODY]
        self._body_offset = platform_body_offset(sim.scenario)
        # the robot body's measurement noise: its own draws, the world's unchanged
        self._body_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])
        self._leader = sim.scenario.leader_index
        self._period = 1.0 / camera_fps
        self._next_frame_t = 0.0
        self.mocap = context.socket(zmq.PUB)
        self.state = context.socket(zmq.PUB)
        for sock in (self.mocap, self.state):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.SNDHWM, 1000)
        self.mocap_address = _bind_any_port(self.mocap, host)
        self.state_address = _bind_any_port(self.state, host)
        self.frames_published = 0
        self.niceness = 0

    def __call__(self, t: float) -> None:
        import zmq

        sim = self._sim
        wall_minus_sim = time.time() - sim.server.sim_time()
        for frame in sim.server.pop_mocap():
            position, quaternion = self._robot_body(frame.t_capture)
            message = _mocap_message(
                self._names, frame.t_capture + wall_minus_sim,
                np.vstack([frame.positions, position]),
                np.vstack([frame.quaternions, quaternion]), np.append(frame.valid, True))
            try:
                self.mocap.send(message, zmq.NOBLOCK)
                self.frames_published += 1
            except zmq.Again:
                pass  # no subscriber keeps up: drop, as a mocap bridge does
        if t >= self._next_frame_t:
            self._next_frame_t = max(self._next_frame_t + self._period, t)
            world, i = sim.world, self._leader
            platform = world.platform_state()
            leader = (world.positions[i].copy(), world.quaternions[i].copy(),
                      world.velocities[i].copy(), world.body_rates[i].copy())
            try:
                self.state.send_pyobj((t + wall_minus_sim, leader, platform), zmq.NOBLOCK)
            except zmq.Again:
                pass

    def _robot_body(self, t_capture: float) -> tuple[np.ndarray, np.ndarray]:
        """The robot body's measured pose at `t_capture` (sim s): the platform's true pose
        less the pad offset, with the drones' position and attitude noise (MocapSpec)."""
        from swarmhive.geometry import quat_from_yaw, rot_z

        spec = self._sim.scenario.mocap
        platform = self._sim.world.platform_state(t_capture)
        noise = self._body_rng.standard_normal(4)
        position = (platform.position - rot_z(platform.yaw) @ self._body_offset
                    + noise[:3] * spec.position_noise_m)
        return position, quat_from_yaw(platform.yaw + noise[3] * spec.attitude_noise_rad)


def _mocap_message(names: list[str], t_wall: float, positions: np.ndarray,
                   quaternions: np.ndarray, valid: np.ndarray) -> bytes:
    from swarmhive.mission.mocap_stream import encode_frame

    return encode_frame(t_wall, names, positions, quaternions, valid)


def _bind_any_port(sock, host: str) -> str:
    import zmq

    sock.bind(f"tcp://{host}:*")
    return sock.getsockopt(zmq.LAST_ENDPOINT).decode()


def _world_report(sim, publisher: _WorldPublisher) -> dict:
    """status (per drone, sim.contact.DroneStatus names), touchdown_xy (N, 2) m in the platform
    frame, positions (N, 3) m world frame, locked / flying per simulated Crazyflie, the setpoints
    each refused (by packet type), the server's ticks and error."""
    from swarmhive.sim.contact import DroneStatus

    with sim.server.lock:
        return {
            "status": [DroneStatus(int(s)).name for s in sim.world.status],
            "touchdown_xy": np.array(sim.world.touchdown_xy, dtype=float).tolist(),
            "positions": np.array(sim.world.positions, dtype=float).tolist(),
            "locked": [d.locked for d in sim.server.drones],
            "refused": [dict(d.refused) for d in sim.server.drones],
            "flying": [d.flying for d in sim.server.drones],
            "ticks": sim.server.ticks,
            "max_tick_gap_s": sim.server.max_tick_gap_s,
            "cpu_s": time.process_time(), "niceness": publisher.niceness,
            "datagrams": sum(d.packets_received for d in sim.server.drones),
            "mocap_frames_published": publisher.frames_published,
            "server_error": None if sim.server.error is None else repr(sim.server.error)}


def _ignore_ctrl_c() -> None:
    """A terminal's Ctrl-C reaches the whole process group: the parent alone handles it and
    stops its children through their pipes."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _world_main(pipe: Connection, args: WorldArgs) -> None:
    import zmq

    from swarmhive.sim.crtp.sitl import SitlSimulator

    _ignore_ctrl_c()
    niceness = _raise_priority()
    context = zmq.Context()
    try:
        sim = SitlSimulator(args.scenario, args.seed, args.start_positions, args.start_yaws,
                            args.host, args.base_port, args.vbat_v, args.mocap_bridge)
        publisher = _WorldPublisher(sim, context, args.host, args.camera_fps, args.seed)
        publisher.niceness = niceness
        sim.server.tick_listener = publisher
        sim.__enter__()
    except Exception as err:  # reported to the parent as one line
        pipe.send(("failed", f"{type(err).__name__}: {err}"))
        context.destroy(linger=0)
        return
    pipe.send(("ready", {"mocap_address": publisher.mocap_address,
                         "state_address": publisher.state_address,
                         "clock_origin_monotonic": sim.clock_origin_monotonic}))
    try:
        _serve_requests(pipe, lambda: _world_report(sim, publisher))
    finally:
        sim.__exit__(None, None, None)
        context.destroy(linger=0)


_WORLD_NICENESS, _CAMERA_NICENESS = -10, -5


def _raise_priority(niceness: int = _WORLD_NICENESS) -> int:
    """The world before everything else on this machine where the OS lets us (root, or
    CAP_SYS_NICE): physics and motion capture do not wait for anyone's CPU in a lab. Returns
    the niceness the process runs at."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, 0, niceness)
    except OSError:
        pass  # an unprivileged user keeps the default; the world still has its own process
    return os.getpriority(os.PRIO_PROCESS, 0)


def _serve_requests(pipe: Connection, report) -> None:
    """Answer 'report' until 'stop' or the parent's end of the pipe closes."""
    while True:
        try:
            request = pipe.recv()
        except (EOFError, OSError):
            return  # the parent is gone
        if request == "stop":
            return
        try:
            pipe.send(report())
        except (BrokenPipeError, OSError):
            return


# --- the camera process --------------------------------------------------------------------
def _camera_frames(scenario: Scenario, seed: int, state_address: str, context,
                   should_stop) -> Any:
    """The leader's rendered view for each state the world publishes (the newest only: a
    camera that falls behind skips frames), stamped with the world's wall time of it."""
    import zmq

    from swarmhive.sim.render import FrameRenderer, LeaderState

    render_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])
    renderer = FrameRenderer(scenario)
    states = context.socket(zmq.SUB)
    states.setsockopt(zmq.CONFLATE, 1)
    states.setsockopt(zmq.SUBSCRIBE, b"")
    states.setsockopt(zmq.LINGER, 0)
    states.connect(state_address)
    try:
        while not should_stop():
            if not states.poll(100):
                continue
            t_wall, leader, platform = states.recv_pyobj()
            yield t_wall, renderer.render(LeaderState(*leader), platform, render_rng)
    finally:
        states.close()


def _camera_main(pipe: Connection, scenario: Scenario, seed: int, state_address: str,
                 host: str) -> None:
    import threading

    import zmq

    from swarmhive.hardware.camera_node import CameraNode

    _ignore_ctrl_c()
    # The leader's own computer in a lab: its frames wait for nobody's CPU either (after the
    # world, whose physics and motion capture it renders).
    niceness = _raise_priority(_CAMERA_NICENESS)
    context = zmq.Context()
    stop = threading.Event()
    try:
        frames = _camera_frames(scenario, seed, state_address, context, stop.is_set)
        node = CameraNode.from_scenario(scenario, frames, f"tcp://{host}:*")
        address = node.socket.getsockopt(zmq.LAST_ENDPOINT).decode()
    except Exception as err:
        pipe.send(("failed", f"{type(err).__name__}: {err}"))
        context.destroy(linger=0)
        return
    pipe.send(("ready", {"camera_address": address}))

    def report() -> dict:
        return {"camera_cpu_s": time.process_time(), "camera_niceness": niceness,
                "frames_processed": node.frames_processed,
                "detections_sent": node.detections_sent}

    def serve() -> None:
        _serve_requests(pipe, report)
        stop.set()

    threading.Thread(target=serve, name="control", daemon=True).start()
    try:
        node.run(should_stop=stop.is_set)
    finally:
        stop.set()
        node.close()
        context.destroy(linger=0)
