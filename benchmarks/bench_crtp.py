"""CRTP endpoint timings: cflib's full connection and a parameter round trip to the simulator,
beside a raw UDP echo round trip on loopback measured in the same run (the floor any CRTP
exchange pays). Run: .venv/bin/python benchmarks/bench_crtp.py"""

from __future__ import annotations

import socket
import statistics
import threading
import time

import cflib.crtp
import numpy as np
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from swarmhive.config import load_scenario
from swarmhive.sim.crtp.sitl import SitlSimulator

START = np.array([[-3.0, 0.0, 0.0], [-3.4, 0.4, 0.0], [-3.4, -0.4, 0.0]])


def udp_echo_rtt_ms(n: int = 200) -> float:
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))

    def echo():
        for _ in range(n):
            data, address = server.recvfrom(64)
            server.sendto(data, address)

    threading.Thread(target=echo, daemon=True).start()
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.connect(server.getsockname())
    samples = []
    for _ in range(n):
        t = time.perf_counter()
        client.send(b"\xff")
        client.recv(64)
        samples.append((time.perf_counter() - t) * 1e3)
    return statistics.median(samples)


def main() -> None:
    cflib.crtp.init_drivers()
    sim = SitlSimulator(load_scenario(), seed=0, start_positions=START, base_port=24850)
    with sim:
        t = time.perf_counter()
        with SyncCrazyflie(sim.server.uris[0], cf=Crazyflie()) as scf:
            scf.wait_for_params()
            connect_s = time.perf_counter() - t
            updated = threading.Event()
            scf.cf.param.add_update_callback(group="stabilizer", name="estimator",
                                             cb=lambda *_: updated.set())
            samples = []
            for _ in range(50):
                updated.clear()
                t = time.perf_counter()
                scf.cf.param.request_param_update("stabilizer.estimator")
                updated.wait(1.0)
                samples.append((time.perf_counter() - t) * 1e3)
        ticks_per_s = sim.server.ticks / sim.server.sim_time()
    print(f"cflib open_link + TOCs + all params: {connect_s * 1e3:7.1f} ms")
    print(f"param read round trip (median):      {statistics.median(samples):7.3f} ms")
    print(f"reference, raw UDP echo round trip:  {udp_echo_rtt_ms():7.3f} ms")
    print(f"server control ticks per second:     {ticks_per_s:7.1f} (target 100)")


if __name__ == "__main__":
    main()
