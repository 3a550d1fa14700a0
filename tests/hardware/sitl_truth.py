"""Reading the simulated world's own view after a SITL landing."""

from __future__ import annotations

import time

from swarmhive.sitl import SitlProcesses


def wait_at_rest(sitl: SitlProcesses, where: str = "LANDED_PAD") -> dict:
    """The world's report once every drone's status is `where`, or after 1.5 s (cut drones
    drop the last centimetres), whichever comes first."""
    deadline = time.monotonic() + 1.5
    while True:
        truth = sitl.report()
        if all(s == where for s in truth["status"]) or time.monotonic() > deadline:
            return truth
        time.sleep(0.05)
