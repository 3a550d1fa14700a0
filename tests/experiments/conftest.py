"""Schema validation of the files the CLI writes (the contracts in swarmhive/schemas)."""

import json
from importlib import resources

import pytest
from jsonschema import Draft202012Validator
from referencing import Registry, Resource


def _schema(name: str) -> dict:
    return json.loads(resources.files("swarmhive.schemas").joinpath(name).read_text())


@pytest.fixture(scope="session")
def validate():
    trial = _schema("trial.schema.json")
    results = _schema("results.schema.json")
    registry = Registry().with_resource("trial.schema.json", Resource.from_contents(trial))

    def check(document: dict, kind: str) -> None:
        schema = trial if kind == "trial" else results
        Draft202012Validator(schema, registry=registry).validate(document)

    return check
