"""The world as the backend sees it: clock, statuses, wind, ground effect, reproducibility."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.interface import Mode
from swarmhive.sim.world import DroneStatus, World

START = np.array([[-3.0, 0.0, 0.0], [-3.0, 0.5, 0.0], [-3.0, -0.5, 0.0]])


def hold(world: World, positions: np.ndarray, mode=Mode.POSITION) -> None:
    world.set_setpoints(np.full(3, int(mode)), positions, np.zeros((3, 3)), np.zeros((3, 3)),
                        np.zeros(3))


def noisy_scenario():
    return load_scenario().with_overrides(**{
        "wind.mean_mps": (0.5, 0.2, 0.0), "wind.gust_intensity_mps": 0.5,
        "mocap.position_noise_m": 0.001, "mocap.dropout_prob": 0.1,
        "robot.path.speed_mps": 1.0})


def fly(seed: int) -> tuple[World, list]:
    world = World(noisy_scenario(), np.random.default_rng(seed), START, np.zeros(3))
    hold(world, START + [0.0, 0.0, 1.0])
    world.step_to(3.0)
    return world, world.pop_mocap()


def test_a_trial_is_reproducible_bit_for_bit_from_its_seed():
    a, frames_a = fly(7)
    b, frames_b = fly(7)
    c, _ = fly(8)
    np.testing.assert_array_equal(a.bodies.state, b.bodies.state)
    np.testing.assert_array_equal(a.rotor_speeds, b.rotor_speeds)
    assert len(frames_a) == len(frames_b)
    for fa, fb in zip(frames_a, frames_b, strict=True):
        np.testing.assert_array_equal(fa.positions, fb.positions)
        np.testing.assert_array_equal(fa.valid, fb.valid)
    assert not np.array_equal(a.bodies.state, c.bodies.state)  # gusts differ with the seed


def test_take_off_changes_status_from_idle_to_flying():
    world = World(load_scenario(), np.random.default_rng(0), START, np.zeros(3))
    assert world.status.tolist() == [DroneStatus.IDLE] * 3
    assert DroneStatus.LANDED_FLOOR == 4 and DroneStatus.CRASHED == 3
    hold(world, START + [0.0, 0.0, 1.0])
    world.step_to(3.0)
    assert np.all(world.status == DroneStatus.FLYING)
    np.testing.assert_allclose(world.positions, START + [0.0, 0.0, 1.0], atol=0.02)


def test_step_to_lands_on_the_step_grid_at_or_just_past_the_target():
    world = World(load_scenario(), np.random.default_rng(0), START, np.zeros(3))
    world.step_to(0.0333)
    assert 0.0333 <= world.t < 0.0333 + world.dt
    assert world.t == pytest.approx(round(world.t / world.dt) * world.dt, abs=1e-12)
    t = world.t
    world.step_to(t)  # already there: no step
    assert world.t == t


def test_platform_state_is_the_robots():
    world = World(load_scenario().with_overrides(**{"robot.path.speed_mps": 1.0,
                                                    "robot.path.start_delay_s": 0.0,
                                                    "robot.path.accel_mps2": 0.5}),
                  np.random.default_rng(0), START, np.zeros(3))
    world.step_to(2.0)
    now = world.platform_state()
    assert now.position == pytest.approx(world.robot.state(world.t).position)
    assert world.platform_state(1.0).velocity[0] == pytest.approx(0.5)  # accel 0.5 m/s^2
    assert now.position[2] == pytest.approx(0.70)


def test_hovering_near_the_floor_needs_less_rotor_speed_in_ground_effect():
    speeds = {}
    for ground_effect in (True, False):
        scenario = load_scenario().with_overrides(**{"sim.ground_effect": ground_effect})
        world = World(scenario, np.random.default_rng(0), START, np.zeros(3))
        hold(world, START + [0.0, 0.0, 0.02])  # rotors ~4 cm above the floor
        world.step_to(4.0)
        assert np.all(world.status == DroneStatus.FLYING)
        speeds[ground_effect] = world.rotor_speeds.mean(axis=1)
    # Cheeseman-Bennett at 4 cm: the leader's 38 mm rotors gain ~6 %, so ~3 % less speed.
    assert np.all(speeds[True] < speeds[False] * 0.995)
    assert speeds[True][0] < speeds[False][0] * 0.985


def test_steady_wind_blows_a_hovering_drone_downwind():
    scenario = load_scenario().with_overrides(**{"wind.mean_mps": (2.0, 0.0, 0.0)})
    world = World(scenario, np.random.default_rng(0), START, np.zeros(3))
    hold(world, START + [0.0, 0.0, 1.0])
    world.step_to(3.0)
    offset = world.positions[:, 0] - START[:, 0]
    assert np.all(offset > 0.005)  # blown downwind
    assert np.all(offset < 0.2)


def test_set_wind_changes_the_mean_wind_mid_flight():
    world = World(load_scenario(), np.random.default_rng(0), START, np.zeros(3))
    hold(world, START + [0.0, 0.0, 1.0])
    world.step_to(3.0)
    before = world.positions[:, 1].copy()
    world.set_wind(np.array([0.0, -3.0, 0.0]))
    world.step_to(4.0)
    assert np.all(world.positions[:, 1] < before - 0.005)  # blown towards -y
