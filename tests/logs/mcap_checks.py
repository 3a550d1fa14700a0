"""Checks every flight log must pass, simulated or flown: read back with the mcap reader, each
channel's schema is a Foxglove well-known one or shipped in the package, and every frame a
message names has a transform path to the world."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import foxglove.messages
from mcap.reader import make_reader

from swarmhive.logs.topics import JSON_SCHEMAS
from tests.logs.protobuf_wire import decode


def read_messages(path: Path) -> dict[str, list]:
    """topic -> [(log_time, schema, decoded body)], in the file's order."""
    messages = defaultdict(list)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages():
            if schema.encoding == "protobuf":
                body = decode(schema.data, schema.name, message.data)
            else:
                body = json.loads(message.data)
            messages[channel.topic].append((message.log_time, schema, body))
    return messages


def assert_schemas_known(messages: dict[str, list]) -> None:
    for topic, logged in messages.items():
        schema = logged[0][1]
        if schema.encoding == "protobuf":
            assert schema.name.startswith("foxglove."), topic
            well_known = getattr(foxglove.messages, schema.name.removeprefix("foxglove."))
            assert schema.data == well_known.get_schema().data, topic
        else:
            assert schema.encoding == "jsonschema", topic
            assert json.loads(schema.data) == JSON_SCHEMAS[schema.name], topic


def _frame_ids(body, found: set[str]) -> None:
    if isinstance(body, dict):
        for key, values in body.items():
            if key == "frame_id" or key.endswith("_frame_id"):
                found.update(values)
            for value in values:
                _frame_ids(value, found)


def assert_frames_reach_the_world(messages: dict[str, list]) -> set[str]:
    """Every frame named (protobuf messages: the JSON topics name none) has a /tf path to
    "world"; returns the frames named."""
    parents = {}
    for _, _, body in messages["/tf"]:
        for transform in body["transforms"]:
            parents[transform["child_frame_id"][0]] = transform["parent_frame_id"][0]
    used: set[str] = set()
    for logged in messages.values():
        for _, schema, body in logged:
            if schema.encoding == "protobuf":
                _frame_ids(body, used)
    for frame in used:
        seen = [frame]
        while seen[-1] != "world":
            assert seen[-1] in parents, f"{frame}: no transform from {seen[-1]} toward world"
            seen.append(parents[seen[-1]])
            assert len(seen) < 10, f"{frame}: a cycle in /tf"
    return used
