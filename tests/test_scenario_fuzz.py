"""Bad scenario documents at the edge: only ScenarioError, one line, never a traceback."""

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmhive.cli import main
from swarmhive.config import Scenario, ScenarioError, default_scenario_text, parse_scenario

PAPER = yaml.safe_load(default_scenario_text())

values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=3),
    max_leaves=6)


@st.composite
def mutated_documents(draw):
    """The paper document with 1-4 mutations: a value replaced, a key deleted, a key added."""
    document = copy.deepcopy(PAPER)
    for _ in range(draw(st.integers(1, 4))):
        node = document
        path_depth = draw(st.integers(0, 4))
        for _ in range(path_depth):
            children = ([k for k, v in node.items() if isinstance(v, dict | list)]
                        if isinstance(node, dict) else
                        [i for i, v in enumerate(node) if isinstance(v, dict | list)])
            if not children:
                break
            node = node[draw(st.sampled_from(children))]
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "add" or not keys:
            if isinstance(node, dict):
                node[draw(st.text(min_size=1, max_size=10))] = draw(values)
            else:
                node.append(draw(values))
        elif action == "delete":
            del node[draw(st.sampled_from(keys))]
        else:
            key = draw(st.sampled_from(keys))
            old = node[key]
            if isinstance(old, int | float) and not isinstance(old, bool) and draw(st.booleans()):
                node[key] = old * draw(st.sampled_from([-1, 0, 1e-9, 1e9, float("inf")]))
            else:
                node[key] = draw(values)
    return document


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_documents())
def test_random_scenario_documents_raise_only_scenario_error(document):
    try:
        scenario = parse_scenario(document)
    except ScenarioError as err:
        message = str(err)
        assert message and "\n" not in message
        assert not message.startswith("Traceback")
    else:
        assert isinstance(scenario, Scenario)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(document=mutated_documents())
def test_scenario_check_never_prints_a_traceback(document, tmp_path, capsys):
    path = tmp_path / "mutated.yaml"
    path.write_text(yaml.safe_dump(document))
    code = main(["scenario", "check", str(path)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    assert code in (0, 2)
    if code == 2:
        assert captured.err.startswith("swarmhive: error: ") and captured.err.count("\n") == 1


@pytest.mark.parametrize("document", [None, [], "text", 3])
def test_top_level_documents_that_are_not_mappings_are_named(document):
    with pytest.raises(ScenarioError, match="^scenario: the document must be a mapping"):
        parse_scenario(document)


@pytest.mark.parametrize("overrides, field", [
    ({"pad.radius_m": 0.2}, "pad: pad radius 0.200 m is too small"),
    ({"robot.path.speed_mps": 2.5}, "robot.path.speed_mps: 2.5 m/s is faster"),
    ({"faults.mocap_freeze_drone": 3}, "faults.mocap_freeze_drone: drone index 3"),
    ({"faults.mocap_swap_drones": [1, 1]}, "faults.mocap_swap_drones"),
    ({"faults.frame_drop_prob": 1.5}, "faults.frame_drop_prob:"),
    ({"faults.weak_motor_factor": 0.0}, "faults.weak_motor_factor:"),
])
def test_physically_impossible_scenarios_name_the_field(overrides, field):
    document = copy.deepcopy(PAPER)
    for path, value in overrides.items():
        node = document
        *parents, leaf = path.split(".")
        for key in parents:
            node = node.setdefault(key, {})
        node[leaf] = value
    with pytest.raises(ScenarioError) as err:
        parse_scenario(document)
    assert str(err.value).startswith(field) and "\n" not in str(err.value)
