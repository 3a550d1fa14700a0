"""Helpers for the replay tests: fly one short trial with its log, and rewrite a log's messages."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from swarmhive.config import load_scenario
from swarmhive.experiments.fly import fly_sim

# The paper scenario with a static pad, seed 3: lands in 5.6 s of sim time, about 2.5 s of
# wall time here, through take-off, search, track, descent and landing.
SHORT_FLIGHT = {"speed_mps": 0.0, "seed": 3}


def fly_short_flight(out: Path) -> Path:
    """Fly the short trial into `out` (trial.json, flight.mcap) and return the log's path."""
    scenario = load_scenario(None).with_overrides(
        **{"robot.path.speed_mps": SHORT_FLIGHT["speed_mps"]})
    fly_sim(scenario, "paper", SHORT_FLIGHT["seed"], out, quiet=True)
    return out / "flight.mcap"


Edit = Callable[[str, dict], dict | None]


def rewrite_log(source: Path, target: Path, edit: Edit, topics: set[str]) -> None:
    """Copy `source` to `target`, passing the JSON messages of `topics` through
    `edit(topic, document)` (return the new document, or None to drop the message)."""
    with source.open("rb") as stream, target.open("wb") as out:
        reader = make_reader(stream)
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start()
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            data = message.data
            if channel.topic in topics:
                document = edit(channel.topic, json.loads(data))
                if document is None:
                    continue
                data = json.dumps(document).encode()
            if channel.id not in channels:
                if schema.id not in schemas:
                    schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                                schema.data)
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id])
            writer.add_message(channels[channel.id], message.log_time, data,
                               message.publish_time, message.sequence)
        writer.finish()


def edit_scenario(document: dict, change: Callable[[dict], None]) -> dict:
    """A /mission/config document with its scenario YAML changed in place by `change`."""
    scenario = yaml.safe_load(document["scenario_yaml"])
    change(scenario)
    return {**document, "scenario_yaml": yaml.safe_dump(scenario, sort_keys=False)}
