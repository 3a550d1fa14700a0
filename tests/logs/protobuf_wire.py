"""A minimal protobuf reader for the tests: decodes Foxglove's messages by the schema stored in
the MCAP file itself (a FileDescriptorSet), so no protobuf runtime is needed.

`decode(schema_data, type_name, data)` gives a dict of field name -> list of values: strings
for string fields, dicts for message fields, ints for varints, bytes for the rest.
"""

from __future__ import annotations

import struct

# Field numbers of descriptor.proto (google/protobuf/descriptor.proto), the schemas' own format.
_FILE_SET_FILE, _FILE_PACKAGE, _FILE_MESSAGE = 1, 2, 4
_MESSAGE_NAME, _MESSAGE_FIELD, _MESSAGE_NESTED = 1, 2, 3
_FIELD_NAME, _FIELD_NUMBER, _FIELD_TYPE, _FIELD_TYPE_NAME = 1, 3, 5, 6
_TYPE_STRING, _TYPE_MESSAGE = 9, 11


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def wire_fields(data: bytes) -> list[tuple[int, int, object]]:
    """(field number, wire type, raw value) of each field in `data`, in order."""
    fields = []
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            value, i = struct.unpack_from("<d", data, i)[0], i + 8
        elif wire == 2:
            length, i = _varint(data, i)
            value, i = data[i:i + length], i + length
        elif wire == 5:
            value, i = struct.unpack_from("<f", data, i)[0], i + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        fields.append((number, wire, value))
    return fields


def _strings(fields, number: int) -> list[str]:
    return [bytes(v).decode() for n, _, v in fields if n == number]


def message_types(schema_data: bytes) -> dict[str, dict[int, tuple[str, int, str]]]:
    """Full message name -> {field number: (name, type, type name)} from a FileDescriptorSet."""
    types: dict[str, dict[int, tuple[str, int, str]]] = {}

    def add(message: bytes, scope: str) -> None:
        fields = wire_fields(message)
        name = f"{scope}.{_strings(fields, _MESSAGE_NAME)[0]}".lstrip(".")
        table = {}
        for n, _, raw in fields:
            if n == _MESSAGE_FIELD:
                f = wire_fields(bytes(raw))
                number = next(v for k, _, v in f if k == _FIELD_NUMBER)
                kind = next(v for k, _, v in f if k == _FIELD_TYPE)
                type_name = (_strings(f, _FIELD_TYPE_NAME) or [""])[0].lstrip(".")
                table[number] = (_strings(f, _FIELD_NAME)[0], kind, type_name)
            elif n == _MESSAGE_NESTED:
                add(bytes(raw), name)
        types[name] = table

    for n, _, file in wire_fields(schema_data):
        if n != _FILE_SET_FILE:
            continue
        fields = wire_fields(bytes(file))
        package = (_strings(fields, _FILE_PACKAGE) or [""])[0]
        for k, _, message in fields:
            if k == _FILE_MESSAGE:
                add(bytes(message), package)
    return types


def decode(schema_data: bytes, type_name: str, data: bytes) -> dict[str, list]:
    types = message_types(schema_data)

    def walk(name: str, payload: bytes) -> dict[str, list]:
        table = types[name]
        out: dict[str, list] = {}
        for number, _, raw in wire_fields(payload):
            if number not in table:
                continue
            field_name, kind, nested = table[number]
            if kind == _TYPE_STRING:
                value: object = bytes(raw).decode()  # type: ignore[arg-type]
            elif kind == _TYPE_MESSAGE:
                value = walk(nested, bytes(raw))  # type: ignore[arg-type]
            else:
                value = raw
            out.setdefault(field_name, []).append(value)
        return out

    return walk(type_name, data)
