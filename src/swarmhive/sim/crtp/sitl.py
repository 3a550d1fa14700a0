"""Software in the loop: a World served as Crazyflies, with its motion capture and camera.

    sim = SitlSimulator(scenario, seed=1, start_positions=..., start_yaws=...)
    with sim:
        swarm = parse_swarm(sim.crazyflies_document())         # swarmhive.hardware
        backend = CflibBackend(swarm, sim.pose_source(), receiver,
                               t0_monotonic=sim.clock_origin_monotonic)
        node = CameraNode(sim.camera_frames(), tracker, "tcp://127.0.0.1:5556")  # a thread
        ... fly ...

The world runs in lock-step with wall time on the server thread (`CrtpServer`). Passing
`clock_origin_monotonic` as the backend's time origin makes the backend's clock the sim clock,
so motion-capture frames need no conversion. `camera_frames()` renders the leader's view at
the camera's frame rate, in real time, stamped with the wall clock as a Pi's camera would be.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from swarmhive.config import Scenario
from swarmhive.mission.interface import MocapFrame
from swarmhive.sim.crtp.server import BASE_PORT, CrtpServer
from swarmhive.sim.world import World


def crazyflies_document(scenario: Scenario, uris: list[str], start_positions: np.ndarray
                        ) -> dict:
    """A crazyflies.yaml document (as parsed YAML) for `scenario`'s drones served on `uris`."""
    robots = {}
    for i, drone in enumerate(scenario.drones):
        robots[drone.name] = {
            "enabled": True, "uri": uris[i], "type": drone.vehicle, "role": drone.role,
            "initial_position": np.asarray(start_positions[i], dtype=float).tolist()}
    types = {d.vehicle: {"vehicle": d.vehicle} for d in scenario.drones}
    # No walls in the simulator: a fence around everywhere a trial can go (the robot drives
    # at most a few tens of metres), with a lab's ceiling.
    safety = {"fence_min_m": [-60.0, -60.0, -0.1], "fence_max_m": [60.0, 60.0, 3.0]}
    return {"robots": robots, "robot_types": types, "safety": safety}


class _SimPoses:
    """The world's motion-capture frames, as a hardware pose source (poll / close)."""

    def __init__(self, server: CrtpServer):
        self._server = server

    def poll(self) -> list[MocapFrame]:
        return self._server.pop_mocap()

    def close(self) -> None:
        pass


class SitlSimulator:
    """`scenario`'s swarm, resting at `start_positions` (N, 3) m, served on `base_port` + i;
    `mocap_bridge` feeds each drone's estimator the world's motion capture itself."""

    def __init__(self, scenario: Scenario, seed: int, start_positions: np.ndarray,
                 start_yaws: np.ndarray | None = None, host: str = "127.0.0.1",
                 base_port: int = BASE_PORT, vbat_v: float | list[float] = 4.0,
                 mocap_bridge: bool = False):
        n = len(scenario.drones)
        world_rng, self._render_rng = (np.random.default_rng(s) for s in
                                       np.random.SeedSequence(seed).spawn(2))
        self.scenario = scenario
        self.start_positions = np.asarray(start_positions, dtype=float)
        yaws = np.zeros(n) if start_yaws is None else np.asarray(start_yaws, dtype=float)
        self.world = World(scenario, world_rng, self.start_positions, yaws)
        self.server = CrtpServer(self.world, n, host, base_port, vbat_v=vbat_v,
                                 firmware=scenario.firmware, mocap_bridge=mocap_bridge)
        self.frames_rendered = 0

    def __enter__(self) -> SitlSimulator:
        self.server.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.stop()

    @property
    def clock_origin_monotonic(self) -> float:
        """time.monotonic() at sim time 0: the backend's t0 for a shared clock."""
        return self.server.monotonic_at_start - self.server.t_sim_start

    def crazyflies_document(self) -> dict:
        """A crazyflies.yaml document (as parsed YAML) naming the simulated drones' UDP URIs."""
        return crazyflies_document(self.scenario, self.server.uris, self.start_positions)

    def pose_source(self) -> _SimPoses:
        return _SimPoses(self.server)

    def camera_frames(self, max_frames: int | None = None
                      ) -> Iterator[tuple[float, np.ndarray]]:
        """The leader's rendered view at the camera's fps, paced by wall time:
        (t_capture wall-clock s, grey HxW uint8)."""
        from swarmhive.sim.render import FrameRenderer, LeaderState

        renderer = FrameRenderer(self.scenario)
        i = self.scenario.leader_index
        period = 1.0 / self.scenario.camera.fps
        next_t = time.monotonic()
        while max_frames is None or self.frames_rendered < max_frames:
            time.sleep(max(0.0, next_t - time.monotonic()))
            next_t += period
            t_wall = time.time()
            with self.server.lock:
                world = self.world
                platform = world.platform_state()
                state = (world.positions[i].copy(), world.quaternions[i].copy(),
                         world.velocities[i].copy(), world.body_rates[i].copy())
            image = renderer.render(LeaderState(*state), platform, self._render_rng)
            self.frames_rendered += 1
            yield t_wall, image
