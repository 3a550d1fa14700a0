"""A scenario: one document holding a ground station's configuration and the world it flies in.

The two halves are separate types (`Scenario.ground_station`, `Scenario.world`): the ground
station is built from the first only, the simulator from both. The file keeps them in one flat
document, section by section (config/ground_station.py and config/world.py say which is which).
"""

from __future__ import annotations

from typing import Any

from pydantic import model_validator

from swarmhive.config.ground_station import GroundStationConfig, GroundStationSections
from swarmhive.config.pad_layout import slots_for
from swarmhive.config.randomize import RandomizeSpec, draw_fragment
from swarmhive.config.vehicles import ControllerGains
from swarmhive.config.world import WorldSections, WorldSpec


class Scenario(WorldSections, GroundStationSections):
    """One trial's whole configuration: the ground station's sections and the world's."""

    description: str = ""
    randomize: RandomizeSpec | None = None  # world sections drawn per trial (config.randomize)

    @model_validator(mode="after")
    def _physically_possible(self) -> Scenario:
        # A pad too small for the swarm, or slots that overlap: a bad file fails at load time.
        radii = [self.vehicles[d.vehicle].body_radius_m for d in self.drones]
        try:
            slots_for(self.pad, radii)
        except ValueError as err:
            raise ValueError(f"pad: {err}") from None
        speed, top = self.robot.path.speed_mps, self.planner.max_velocity_mps
        if speed > top:
            raise ValueError(f"robot.path.speed_mps: {speed:g} m/s is faster than the drones "
                             f"can follow (planner.max_velocity_mps {top:g} m/s)")
        bands = self.randomize.robot if self.randomize is not None else None
        if bands is not None and bands.speed_mps[1] > top:
            raise ValueError(f"randomize.robot.speed_mps: up to {bands.speed_mps[1]:g} m/s is "
                             f"faster than the drones can follow (planner.max_velocity_mps "
                             f"{top:g} m/s)")
        n, faults = len(self.drones), self.faults
        for name in ("mocap_dropout_drone", "mocap_freeze_drone", "follower_link_loss_drone",
                     "weak_motor_drone"):
            index = getattr(faults, name)
            if index is not None and index >= n:
                raise ValueError(f"faults.{name}: drone index {index} but only {n} drones")
        pair = faults.mocap_swap_drones
        if pair is not None and (max(pair) >= n or min(pair) < 0 or pair[0] == pair[1]):
            raise ValueError(f"faults.mocap_swap_drones: {list(pair)} is not two different "
                             f"drones of {n}")
        return self

    @property
    def ground_station(self) -> GroundStationConfig:
        """The part of this scenario a ground station is configured with: no world in it."""
        return GroundStationConfig(**{name: getattr(self, name)
                                      for name in GroundStationConfig.model_fields})

    @property
    def world(self) -> WorldSpec:
        """The simulated world this scenario flies in (only the simulator reads it)."""
        return WorldSpec(**{name: getattr(self, name) for name in WorldSpec.model_fields})

    def drawn(self, seed: int) -> tuple[Scenario, dict]:
        """The concrete scenario of the trial of `seed` and the fragment drawn for it (the
        `drawn` of trial.json); a scenario without `randomize:` is its own draw, fragment {}."""
        if self.randomize is None:
            return self, {}
        from swarmhive.config.loading import merge, parse_scenario

        document = self.model_dump(mode="python")
        fragment = draw_fragment(self.randomize, seed, document)
        return parse_scenario(merge(document, fragment)), fragment

    def controller_for(self, vehicle: str) -> ControllerGains:
        return self.controllers.get(vehicle, ControllerGains())

    def with_overrides(self, **dotted: Any) -> Scenario:
        """A copy with dotted-path overrides, e.g. `{"robot.path.speed_mps": 1.5}`, validated."""
        document = self.model_dump(mode="python")
        for path, value in dotted.items():
            node = document
            *parents, leaf = path.split(".")
            for key in parents:
                node = node[key]
            node[leaf] = value
        from swarmhive.config.loading import parse_scenario

        return parse_scenario(document)


