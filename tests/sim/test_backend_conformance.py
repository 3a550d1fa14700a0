"""The simulator passes the same backend conformance check as the lab's cflib path."""

import numpy as np

from swarmhive.config import load_scenario
from swarmhive.experiments.trial import start_positions
from swarmhive.mission.interface import check_backend
from swarmhive.sim.backend import SimBackend


def test_sim_backend_passes_the_backend_conformance_check():
    scenario = load_scenario()
    positions, yaws = start_positions(scenario, np.random.default_rng(0))
    backend = SimBackend(scenario, 0, positions, yaws)
    check_backend(backend, duration_s=0.5)
    truth = backend.truth()
    assert truth.landed_on_pad.shape == (3,) and not truth.crashed.any()
