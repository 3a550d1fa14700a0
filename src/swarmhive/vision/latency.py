"""How late the ground station receives each of the leader's detections.

Per frame: the Pi 4's processing (capture hand-off, AprilTag 3 and flow, pose, publishing) and
the Wi-Fi link to the ground station, each a normal draw clipped at zero. The defaults in
`LatencyModel` (config.py) are estimates, not measurements of the paper's hardware, which the
paper does not report:
- processing 40 +- 8 ms: one frame period of camera buffering (33 ms at 30 fps; picamera
  documentation, "camera hardware" chapter: frames are delivered after full readout) plus
  AprilTag 3 at decimate 2 on a Pi 4 Cortex-A72 core, taken as 2-3x the 2-4.5 ms we measure on
  an x86 core (benchmarks/bench_vision.py), minus the overlap of readout and processing.
- link 5 +- 2 ms: a ROS message over a local 5 GHz Wi-Fi hop.
Measure on the real Pi and put the figures in the scenario file (vision.latency).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import LatencyModel


class PiLatencyModel:
    """Draws the delay (s) from a frame's capture to its detection reaching the ground station."""

    def __init__(self, spec: LatencyModel, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng

    def sample_processing(self) -> float:
        """Processing time on the Pi (s), >= 0."""
        return max(0.0, float(self.rng.normal(self.spec.processing_mean_s,
                                              self.spec.processing_std_s)))

    def sample_link(self) -> float:
        """Link delay to the ground station (s), >= 0."""
        return max(0.0, float(self.rng.normal(self.spec.link_mean_s, self.spec.link_std_s)))

    def sample_split(self) -> tuple[float, float]:
        """(processing, link) delays (s), drawn in that order."""
        return self.sample_processing(), self.sample_link()

    def sample(self) -> float:
        """Processing plus link (s): `t_arrival = t_capture + sample()`."""
        return sum(self.sample_split())
