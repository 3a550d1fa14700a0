"""A Foxglove WebSocket client, as the Foxglove app is one: it offers both subprotocols of the
protocol, foxglove.websocket.v1 and its successor foxglove.sdk.v1 (the only one foxglove-sdk's
server accepts since 0.2x; the messages used here are the same in both), subscribes to every
channel advertised and counts the messages on each. The client is tornado's websocket client
(tornado, pinned in the test extra)."""

from __future__ import annotations

import asyncio
import json
import struct
import threading

from tornado.websocket import websocket_connect

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
MESSAGE_DATA = 0x01  # server -> client binary opcode of a message on a subscribed channel


async def _connect(port: int, done: threading.Event):
    """Connect, trying again while no server listens yet (one that starts with the flight)."""
    while True:
        try:
            return await websocket_connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS)
        except OSError:
            if done.is_set():
                raise
            await asyncio.sleep(0.2)


async def watch(port: int, flight_done: threading.Event,
                connected: threading.Event | None = None
                ) -> tuple[str | None, dict[int, str], dict[str, int]]:
    """Connect, subscribe to every advertised channel (also those advertised later), count
    messages per topic until the flight has ended and the stream has gone quiet. Returns the
    subprotocol, the channels (id -> topic) and the counts."""
    connection = await _connect(port, flight_done)
    channels: dict[int, str] = {}
    counts: dict[str, int] = {}
    subscriptions: dict[int, int] = {}
    try:
        while True:
            try:
                frame = await asyncio.wait_for(connection.read_message(), timeout=2.0)
            except TimeoutError:
                if flight_done.is_set():
                    break
                continue
            if frame is None:
                break
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    new = []
                    for channel in message["channels"]:
                        channels[channel["id"]] = channel["topic"]
                        subscriptions[len(subscriptions) + 1] = channel["id"]
                        new.append({"id": len(subscriptions), "channelId": channel["id"]})
                    await connection.write_message(json.dumps({"op": "subscribe",
                                                               "subscriptions": new}))
                    if connected is not None:
                        connected.set()
            elif frame[0] == MESSAGE_DATA:
                subscription = struct.unpack_from("<I", frame, 1)[0]
                topic = channels[subscriptions[subscription]]
                counts[topic] = counts.get(topic, 0) + 1
    finally:
        protocol = connection.selected_subprotocol
        connection.close()
    return protocol, channels, counts
