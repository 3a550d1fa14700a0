"""Software in the loop: the simulator served as a lab is, in processes of its own.

`SitlProcesses` runs the simulated world (its Crazyflies over UDP, its motion capture over
ZeroMQ) and the leader's camera node in separate processes; the ground station reaches them
only through those transports. This package joins `sim` and `hardware`, which never import
each other.
"""

from swarmhive.sitl.processes import SitlError, SitlProcesses

__all__ = ["SitlError", "SitlProcesses"]
