"""The simulator as a Crazyflie: CRTP over UDP, one port per simulated drone.

cflib's UDP driver (`udp://127.0.0.1:19850` and up, as CrazySim uses) sends one CRTP packet
per datagram: byte 0 the header (port << 4 | 3 << 2 | channel), then up to 30 payload bytes.
`wire` holds the protocol's numbers and encodings, `firmware` one drone's onboard answer to
them (tables of contents, parameters, log blocks, commanders, estimator, supervisor),
`server` the sockets and the lock-step loop that steps a simulated world at wall time.
"""

from swarmhive.sim.crtp.firmware import DroneState, SimulatedCrazyflie
from swarmhive.sim.crtp.server import BASE_PORT, CrtpServer, uri_for

__all__ = ["BASE_PORT", "CrtpServer", "DroneState", "SimulatedCrazyflie", "uri_for"]
