"""A scenario: one document holding a ground station's configuration and the world it flies in.

The two halves are separate types (`Scenario.ground_station`, `Scenario.world`): the ground
station is built from the first only, the simulator from both. The file keeps them in one flat
document, section by section (config/ground_station.py and config/world.py say which is which).
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, model_validator

from swarmhive.config.base import StrictModel
from swarmhive.config.ground_station import (
    CameraSpec,
    EstimatorSpec,
    GroundStationConfig,
    HealthSpec,
    MethodSpec,
    MissionSpec,
    PadSpec,
    PlannerSpec,
    PlatformPrior,
    TagSpec,
    default_methods,
)
from swarmhive.config.pad_layout import slots_for
from swarmhive.config.vehicles import ControllerGains, DroneSpec, VehicleType
from swarmhive.config.world import (
    FaultSpec,
    FirmwareSpec,
    LinkSpec,
    MocapSpec,
    RobotSpec,
    SimSpec,
    SwarmStart,
    VisionSpec,
    WindSpec,
    WorldSpec,
)


class Scenario(StrictModel):
    name: str = "paper"
    description: str = ""
    vehicles: dict[str, VehicleType]
    controllers: dict[str, ControllerGains] = {}
    drones: list[DroneSpec]
    start: SwarmStart = SwarmStart()
    robot: RobotSpec = RobotSpec()
    pad: PadSpec = PadSpec()
    tag: TagSpec = TagSpec()
    camera: CameraSpec = CameraSpec()
    vision: VisionSpec = VisionSpec()
    platform: PlatformPrior = PlatformPrior()
    health: HealthSpec = HealthSpec()
    firmware: FirmwareSpec = FirmwareSpec()
    mocap: MocapSpec = MocapSpec()
    link: LinkSpec = LinkSpec()
    wind: WindSpec = WindSpec()
    planner: PlannerSpec = PlannerSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    mission: MissionSpec = MissionSpec()
    sim: SimSpec = SimSpec()
    faults: FaultSpec = FaultSpec()
    methods: dict[str, MethodSpec] = Field(default_factory=default_methods)

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        names = [d.name for d in self.drones]
        if len(set(names)) != len(names):
            raise ValueError("drone names must be unique")
        if sum(d.role == "leader" for d in self.drones) != 1:
            raise ValueError("exactly one drone must have role 'leader'")
        for i, drone in enumerate(self.drones):
            if drone.vehicle not in self.vehicles:
                raise ValueError(f"drones.{i}.vehicle: unknown vehicle type {drone.vehicle!r}")
        return self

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

    @property
    def leader_index(self) -> int:
        return next(i for i, d in enumerate(self.drones) if d.role == "leader")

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


