"""Scenario and parameter models, YAML loading, and errors that name the field.

A scenario is everything one trial needs, in two halves with separate types:

- `GroundStationConfig` (config/ground_station.py): what a ground station is configured with:
  the vehicles and drones, the pad, tag and camera geometry, planner, estimator, mission,
  methods, the declared platform prior and the health gates. `GroundStation` takes only this.
- `WorldSpec` (config/world.py): the world a trial is flown in: the robot's path, the start,
  motion-capture and link models, wind, the simulator, the drones' firmware and injected faults.

The paper's setup is the embedded default (`scenarios/paper.yaml`); other files say
`base: paper` and give what they change (config/loading.py).

Units are SI, angles in radians unless the field name says `_deg`. Every model forbids unknown
keys, so a typo in a scenario file is an error, not a silently ignored line. Each subsystem owns
one section; add fields there, with units and a source in a comment.
"""

from swarmhive.config.base import (
    NonNegativeFloat,
    PositiveFloat,
    Probability,
    ScenarioError,
    StrictModel,
    Vector3,
)
from swarmhive.config.ground_station import (
    BoardSpec,
    CameraCalibration,
    CameraSpec,
    EstimatorSpec,
    GroundStationConfig,
    HealthSpec,
    ImmSpec,
    MethodSpec,
    MissionSpec,
    PadSpec,
    PlannerSpec,
    PlatformPrior,
    TagSpec,
)
from swarmhive.config.loading import (
    default_scenario_text,
    load_scenario,
    merge,
    parse_scenario,
    resolve_document,
    shipped_scenarios,
    shipped_text,
)
from swarmhive.config.randomize import RandomizeSpec
from swarmhive.config.scenario import Scenario
from swarmhive.config.vehicles import ControllerGains, DroneSpec, VehicleType
from swarmhive.config.world import (
    CameraSensorSpec,
    FaultSpec,
    FirmwareSpec,
    LatencyModel,
    LinkSpec,
    MocapSpec,
    RobotPath,
    RobotSpec,
    SimSpec,
    SwarmStart,
    VisionSpec,
    WindSpec,
    WorldSpec,
)

__all__ = [
    "BoardSpec", "CameraCalibration", "CameraSensorSpec", "CameraSpec", "ControllerGains",
    "DroneSpec", "EstimatorSpec", "FaultSpec", "FirmwareSpec", "GroundStationConfig",
    "HealthSpec", "ImmSpec", "LatencyModel", "LinkSpec", "MethodSpec", "MissionSpec",
    "MocapSpec", "NonNegativeFloat", "PadSpec", "PlannerSpec", "PlatformPrior", "PositiveFloat",
    "Probability", "RandomizeSpec", "RobotPath", "RobotSpec", "Scenario", "ScenarioError",
    "SimSpec", "StrictModel", "SwarmStart", "TagSpec", "Vector3", "VehicleType", "VisionSpec",
    "WindSpec", "WorldSpec", "default_scenario_text", "load_scenario", "merge", "parse_scenario",
    "resolve_document", "shipped_scenarios", "shipped_text",
]
