"""How late the ground station receives each of the leader's detections.

A detection's delay from the frame's mid-exposure to the ground station is
readout + compute + link:
- readout, 12 ms: the Pi Camera v2 (IMX219) in its 2x2-binned 640x480 mode reads out in about
  11 ms (it runs at up to 90 fps in that mode; picamera documentation, "camera hardware"), plus
  half the 8 ms exposure is already counted by stamping mid-exposure.
- compute, by the tracker's mode: a full-frame AprilTag 3 search at decimate 2 takes 4.5 ms on
  one x86 core here (benchmarks/bench_vision.py), and a Pi 4 Cortex-A72 core is about 5x
  slower at this kind of integer image work: 25 ms. In tracking mode (detection in the region
  around the flow-predicted tag, pose, Lucas-Kanade flow) we measure 1.5 ms, a third of the
  full frame: 9 ms on the Pi, with hand-off and publishing. Spread 20 %, normal, clipped at 0.
- link 5 +- 2 ms: a ROS message over a local 5 GHz Wi-Fi hop.
The Pi is busy only while computing, so in tracking mode it keeps up with 30 fps and the
ground station sees a detection every frame; in full-frame search it still does (25 < 33 ms),
but a latency spike makes it skip frames. The paper reports none of these figures: measure on
the real Pi and put them in the scenario file (vision.latency).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import LatencyModel


class PiLatencyModel:
    """Draws the delays (s) between a frame's capture and its detection reaching the ground."""

    def __init__(self, spec: LatencyModel, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng

    @property
    def readout_s(self) -> float:
        return self.spec.readout_s

    def sample_compute(self, tracking: bool) -> float:
        """Compute time on the Pi (s), >= 0: the ROI path when `tracking`, else the full frame."""
        spec = self.spec
        mean = spec.roi_compute_mean_s if tracking else spec.full_frame_compute_mean_s
        return max(0.0, float(self.rng.normal(mean, spec.compute_std_fraction * mean)))

    def sample_link(self) -> float:
        """Link delay to the ground station (s), >= 0."""
        return max(0.0, float(self.rng.normal(self.spec.link_mean_s, self.spec.link_std_s)))

    def sample(self, tracking: bool = False) -> float:
        """Readout plus compute plus link (s): `t_arrival = t_capture + sample()`."""
        return self.readout_s + self.sample_compute(tracking) + self.sample_link()
