"""The crazyflies.yaml-style swarm file: parsed into drones, errors one line naming the field."""

from __future__ import annotations

import pytest
import yaml

from swarmhive.hardware.swarm_file import SwarmFileError, load_swarm_file, parse_swarm

GOOD = """
robots:
  leader:
    uri: radio://0/80/2M/E7E7E7E701
    initial_position: [0.0, 0.0, 0.0]
    type: leader_quad
    role: leader
  cf2:
    uri: radio://0/80/2M/E7E7E7E702
    initial_position: [0.3, 0.3, 0.0]
    type: cf21
    rigid_body: cf2_markers
  cf3:
    enabled: false
    uri: radio://0/80/2M/E7E7E7E703
    type: cf21
robot_types:
  leader_quad: {vehicle: leader262}
  cf21:
    vehicle: crazyflie21
    battery: {voltage_warning: 3.75, voltage_critical: 3.6}
safety:
  fence_min_m: [-2, -2, -0.1]
  fence_max_m: [2, 2, 1.8]
  breach_action: land
"""


def test_swarm_file_gives_drones_in_order_with_types_and_safety(tmp_path):
    path = tmp_path / "crazyflies.yaml"
    path.write_text(GOOD)
    swarm = load_swarm_file(path)
    assert swarm.names == ["leader", "cf2"], "disabled robots are left out"
    leader, follower = swarm.drones
    assert (leader.role, leader.vehicle, leader.rigid_body) == ("leader", "leader262", "leader")
    assert (follower.role, follower.vehicle, follower.rigid_body) == (
        "follower", "crazyflie21", "cf2_markers")
    assert follower.initial_position == (0.3, 0.3, 0.0)
    assert follower.voltage_warning_v == 3.75
    assert swarm.safety.fence_max_m == (2.0, 2.0, 1.8)
    assert swarm.safety.breach_action == "land"


def _refusal(folder, text: str) -> tuple[str, str]:
    """(the one-line error loading `text` as a swarm file gives, the file's path)."""
    path = folder / "crazyflies.yaml"
    path.write_text(text)
    with pytest.raises(SwarmFileError) as err:
        load_swarm_file(path)
    assert "\n" not in str(err.value)
    return str(err.value), str(path)


@pytest.mark.parametrize(("edit", "message"), [
    (("radio://0/80/2M/E7E7E7E702", "serial:/dev/tty"), "robots.cf2.uri"),
    (("type: cf21\n    rigid", "type: cf99\n    rigid"), "robots.cf2.type: 'cf99' is not in"),
    (("role: leader", "role: pilot"), "robots.leader.role"),
    (("role: leader", "role: follower"), "exactly one robot must have role: leader"),
    (("initial_position: [0.3, 0.3, 0.0]", "initial_position: [0.3, 0.3]"),
     "robots.cf2.initial_position"),
    (("E7E7E7E702", "E7E7E7E701"), "share the uri"),
    (("breach_action: land", "breach_action: hover"), "safety: breach_action"),
    (("breach_action: land", "max_sped_mps: 2"), "unknown key 'max_sped_mps'"),
])
def test_a_bad_swarm_file_is_one_line_naming_the_field(tmp_path, edit, message):
    error, path = _refusal(tmp_path, GOOD.replace(*edit))
    assert message in error and path in error


def test_unreadable_and_non_yaml_files_are_explained(tmp_path):
    with pytest.raises(SwarmFileError, match="cannot read"):
        load_swarm_file(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [unclosed\n")
    with pytest.raises(SwarmFileError, match="not valid YAML at line"):
        load_swarm_file(bad)
    with pytest.raises(SwarmFileError, match="needs a 'robots:' mapping"):
        parse_swarm({"crazyflies": []})


PARAMS = GOOD + """
all:
  firmware_logging: {enabled: false}   # crazyswarm2's; the ROS driver's business, not ours
  firmware_params:
    stabilizer: {controller: 2, estimator: 2}
    locSrv: {extPosStdDev: 1e-3}       # YAML 1.1 reads this as a string
"""


def test_firmware_params_merge_all_then_robot_type_then_robot(tmp_path):
    path = tmp_path / "crazyflies.yaml"
    path.write_text(PARAMS.replace(
        "    vehicle: crazyflie21\n",
        "    vehicle: crazyflie21\n    firmware_params: {stabilizer: {controller: 1}}\n").replace(
        "    rigid_body: cf2_markers\n",
        "    rigid_body: cf2_markers\n    firmware_params: {locSrv: {extPosStdDev: 0.002}}\n"))
    leader, follower = load_swarm_file(path).drones
    assert dict(leader.firmware_params) == {"stabilizer.controller": 2.0,
                                            "stabilizer.estimator": 2.0,
                                            "locSrv.extPosStdDev": 1e-3}
    assert dict(follower.firmware_params) == {"stabilizer.controller": 1.0,
                                              "stabilizer.estimator": 2.0,
                                              "locSrv.extPosStdDev": 0.002}


@pytest.mark.parametrize(("edit", "message"), [
    (("controller: 2", "controller: pid"), "all.firmware_params.stabilizer.controller: must be a"
                                           " number, got 'pid'"),
    (("locSrv: {extPosStdDev: 1e-3}", "locSrv: 0.001"), "all.firmware_params.locSrv: must be a"
                                                        " mapping"),
    (("controller: 2", "controller: .nan"), "must be a finite number"),
])
def test_bad_firmware_params_are_one_line_naming_the_key(tmp_path, edit, message):
    error, _ = _refusal(tmp_path, PARAMS.replace(*edit))
    assert message in error


PLATFORM = GOOD + """
platform:
  rigid_body: robot
  pad_offset_m: [0.1, 0.0, 0.7]
  yaw_offset_rad: 0.25
"""


def test_the_platform_body_is_optional_and_read_with_its_offsets(tmp_path):
    assert parse_swarm(yaml.safe_load(GOOD)).platform is None
    path = tmp_path / "crazyflies.yaml"
    path.write_text(PLATFORM)
    platform = load_swarm_file(path).platform
    assert platform is not None
    assert (platform.rigid_body, platform.pad_offset_m, platform.yaw_offset_rad) == (
        "robot", (0.1, 0.0, 0.7), 0.25)


@pytest.mark.parametrize(("edit", "message"), [
    (("rigid_body: robot", "rigid_body: cf2_markers"),
     "platform.rigid_body: 'cf2_markers' is also a drone's rigid body"),
    (("rigid_body: robot", "rigid_body: leader"), "platform.rigid_body: 'leader' is also"),
    (("rigid_body: robot", "rigid_bdy: robot"), "platform: unknown key 'rigid_bdy'"),
    (("  rigid_body: robot\n", ""), "platform.rigid_body: must name the robot's rigid body"),
    (("[0.1, 0.0, 0.7]", "[0.1, 0.7]"), "platform.pad_offset_m: must be three numbers"),
    (("[0.1, 0.0, 0.7]", "[0.1, .nan, 0.7]"), "platform.pad_offset_m: must be finite"),
    (("yaw_offset_rad: 0.25", "yaw_offset_rad: ninety"), "platform.yaw_offset_rad: must be a"),
    (("yaw_offset_rad: 0.25", "yaw_offset_rad: 90"), "platform.yaw_offset_rad: must be within"),
])
def test_a_bad_platform_section_is_one_line_naming_the_field(tmp_path, edit, message):
    error, path = _refusal(tmp_path, PLATFORM.replace(*edit))
    assert message in error and path in error


def test_a_platform_that_is_not_a_mapping_is_refused(tmp_path):
    error, _ = _refusal(tmp_path, GOOD + "platform: robot\n")
    assert "platform: must be a mapping" in error


def test_a_spiral_search_that_leaves_the_geofence_is_refused(tmp_path):
    """The spiral's goals lie within mission.search_radius_m of the take-off centre: in GOOD's
    4 x 4 m fence, taken off 15 cm from its middle, 2 m reaches out of it; 1.5 m does not. A
    method that turns on the spot is not checked."""
    pytest.importorskip("cflib")
    from swarmhive.config import load_scenario
    from swarmhive.hardware.cli import search_inside_fence

    path = tmp_path / "crazyflies.yaml"
    path.write_text(GOOD)
    swarm = load_swarm_file(path)
    scenario = load_scenario()
    assert scenario.methods["predictive"].search_pattern == "spiral"
    with pytest.raises(SwarmFileError) as err:
        search_inside_fence(swarm, scenario, "predictive")
    message = str(err.value)
    assert message.startswith("mission.search_radius_m: 2 m") and "\n" not in message
    assert "1.85 m" in message  # the room the fence leaves round (0.15, 0.15)
    search_inside_fence(swarm, scenario.with_overrides(**{"mission.search_radius_m": 1.5}),
                        "predictive")
    search_inside_fence(swarm, scenario, "paper")  # the spin stays where it took off
    high = scenario.with_overrides(**{"mission.search_radius_m": 1.5,
                                      "mission.search_spiral_height_m": 2.0})
    with pytest.raises(SwarmFileError, match=r"^mission.search_spiral_height_m: "):
        search_inside_fence(swarm, high, "predictive")
