"""`fly --live`: a Foxglove WebSocket client connects to the flight's server while it flies and
receives messages on the log's channels; the pacer holds a simulation to the wall clock.

The client is tests.logs.foxglove_client's."""

from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.experiments.trial import run_trial
from swarmhive.logs import FlightLog
from swarmhive.logs.live import LiveOptions, RealTimePacer, serve
from swarmhive.mission.interface import Observations
from tests.logs.foxglove_client import SUBPROTOCOLS, watch


@pytest.mark.slow
def test_a_foxglove_client_receives_the_flight_while_it_flies(tmp_path) -> None:
    scenario = load_scenario(None).with_overrides(**{"mission.time_limit_s": 2.0,
                                                      "mission.abort_landing_margin_s": 0.0})
    names = [d.name for d in scenario.drones]
    flight_done, connected = threading.Event(), threading.Event()
    with FlightLog(tmp_path / "flight.mcap", names) as flight_log:
        server = serve(flight_log, LiveOptions(port=0))
        result: dict = {}

        def fly() -> None:
            try:
                assert connected.wait(10.0), "no client subscribed"
                result["record"] = run_trial(scenario, "paper", 0, flight_log=flight_log,
                                             extra_sinks=[RealTimePacer(2.0)])
            finally:
                flight_done.set()

        flying = threading.Thread(target=fly)
        flying.start()
        try:
            protocol, channels, counts = asyncio.run(watch(server.port, flight_done, connected))
        finally:
            flying.join()
            server.stop()
    assert protocol in SUBPROTOCOLS
    assert "record" in result
    for topic in ("/tf", "/scene", "/camera/calibration", "/camera/image",
                  "/camera/annotations", "/setpoints", "/mission/slot_error",
                  "/ground_station/observations"):
        assert topic in channels.values(), topic
        assert counts.get(topic, 0) > 0, topic
    # 2 s of flight at 50 Hz: the live stream carries every tick's setpoints
    assert counts["/setpoints"] == pytest.approx(100, abs=5)


def test_pacer_holds_the_simulation_to_the_chosen_rate() -> None:
    wall = [100.0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        wall[0] += seconds

    pacer = RealTimePacer(2.0, clock=lambda: wall[0], sleep=sleep)
    for k in range(11):  # 1 s of backend time, computed instantly
        pacer(None, Observations(t=5.0 + 0.1 * k), None)  # type: ignore[arg-type]
    assert wall[0] == pytest.approx(100.5)  # at rate 2: half a second of wall clock
    wall[0] += 3.0  # a slow stretch: never made up by running faster than the rate
    pacer(None, Observations(t=6.2), None)  # type: ignore[arg-type]
    assert len(slept) == 10 and np.all(np.array(slept) > 0)


@pytest.mark.parametrize(("field", "options"), [("--live-port", {"port": 70000}),
                                                 ("--live-rate", {"rate": 0.0})])
def test_live_options_name_the_bad_field(field, options) -> None:
    with pytest.raises(ValueError, match=field):
        LiveOptions(**options)
