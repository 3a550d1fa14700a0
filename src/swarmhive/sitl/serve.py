"""`swarmhive sitl`: a scenario's swarm served as Crazyflies for any cflib tool, until Ctrl-C.

    swarmhive sitl --scenario circle --crazyflies crazyflies.yaml --camera

The world process (`SitlProcesses`) serves each drone on `udp://HOST:BASE_PORT+i` (cflib's
UDP driver), drives the robot and its tag as the scenario does, publishes the motion capture
on ZeroMQ and, with the mocap bridge (the default), streams each drone's position to its own
estimator as a lab's mocap bridge does. Printed on stdout, one line each: every drone's URI,
the motion-capture address in the form `swarmhive fly --mocap` takes, the camera node's
address (with --camera) and the swarm file written (with --crazyflies). Everything is checked
before anything starts or is written.
"""

from __future__ import annotations

import signal
import socket
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from swarmhive.atomic_files import write_text_atomic
from swarmhive.config import Scenario


class SitlInputError(ValueError):
    """Bad input to `swarmhive sitl`: one line naming the option."""


def check_options(scenario: Scenario, crazyflies: Path | None, base_port: int,
                  host: str) -> None:
    """Raise SitlInputError naming the first option that cannot work."""
    n = len(scenario.drones)
    if not 1024 <= base_port <= 65535 - (n - 1):
        raise SitlInputError(f"--base-port: {base_port} is outside 1024 to {65536 - n} "
                             f"({n} drones take {n} ports)")
    try:
        socket.inet_aton(host)
    except OSError:
        raise SitlInputError(f"--host: {host!r} is not an IPv4 address") from None
    for i in range(n):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind((host, base_port + i))
            except OSError as err:
                raise SitlInputError(f"--base-port: UDP {host}:{base_port + i} for "
                                     f"{scenario.drones[i].name}: {err.strerror}") from None
    if crazyflies is not None:
        if crazyflies.is_dir():
            raise SitlInputError(f"--crazyflies: {crazyflies} is a folder, not a file")
        if not crazyflies.parent.is_dir():
            raise SitlInputError(f"--crazyflies: folder {crazyflies.parent} does not exist")


def serve(scenario: Scenario, seed: int, crazyflies: Path | None, camera: bool,
          base_port: int, host: str, mocap_bridge: bool) -> None:
    """Serve until Ctrl-C (or SIGTERM); prints the addresses, then one line on exit."""
    from swarmhive.experiments.trial import start_positions
    from swarmhive.sitl.processes import SitlProcesses

    check_options(scenario, crazyflies, base_port, host)
    # Where the swarm rests at t = 0, drawn as a simulated trial of this seed draws it.
    positions, yaws = start_positions(scenario, np.random.default_rng(seed))
    sitl = SitlProcesses(scenario, seed, positions, yaws, host=host, base_port=base_port,
                         camera=camera, mocap_bridge=mocap_bridge)
    previous = signal.signal(signal.SIGTERM, _interrupt)
    started = time.monotonic()
    try:
        with sitl:
            if crazyflies is not None:
                write_text_atomic(crazyflies, yaml.safe_dump(sitl.crazyflies_document(),
                                                             sort_keys=False))
            for drone, uri in zip(scenario.drones, sitl.uris, strict=True):
                print(f"{drone.name} {uri}")
            print(f"mocap zmq:{sitl.mocap_address}")
            if camera:
                print(f"camera {sitl.camera_address}")
            if crazyflies is not None:
                print(f"crazyflies {crazyflies}")
            sys.stdout.flush()
            try:
                while True:
                    time.sleep(1.0)
                    truth = sitl.report()  # a world process that died ends the command
                    if truth["server_error"]:
                        raise RuntimeError(f"the world's server failed: {truth['server_error']}")
            except KeyboardInterrupt:
                pass
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"sitl: stopped after {time.monotonic() - started:.0f} s", file=sys.stderr)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt
