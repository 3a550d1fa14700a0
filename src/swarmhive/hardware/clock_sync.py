"""The camera node's clock measured against the ground station's, by a two-way exchange.

The node stamps its frames with its own clock (the Pi's). To put a capture time on the ground
station's clock the offset between the two must be known; a one-way stream cannot give it:
every arrival is `offset + delay` and the delay's smallest value is as unknown as the offset
(the minimum-delay filter over one-way stamps only bounds the offset from one side). So the
ground station asks, as NTP does:

    ground  t1 --request-->  node t2        offset = ((t2 - t1) + (t3 - t4)) / 2
    ground  t4 <--reply----  node t3        delay  = (t4 - t1) - (t3 - t2)

Whatever the two legs' delays are, the true offset lies within `delay / 2` of that estimate
(the error is half the legs' difference, and each leg is at least 0 and at most the whole
delay): a bound that holds for a slow, asymmetric Wi-Fi as much as for loopback. Of the
last `WINDOW` exchanges the one with the smallest delay is kept (NTP's clock filter): the
exchange that queued least is the tightest. The node answers from a thread of its own, so
its frame processing does not sit in the delay.

`ClockServer` is the node's end (a ROUTER socket), `ClockClient` the ground station's (a
DEALER socket and a thread that asks every `period_s`). Offsets are node clock minus ground
clock, s. Two crystals drift apart by tens of microseconds per second: over a window of a few
seconds far below the bound, and the window moves on.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

WINDOW = 16  # exchanges the estimate is chosen from: 4 s at the default period
PERIOD_S = 0.25  # between two requests of the ground station
REPLY_TIMEOUT_S = 1.0  # a reply later than this is a lost exchange
# Two crystals (100 ppm apart at worst) over the window, with room to spare: an exchange whose
# bound and the estimate's are farther apart than this have seen a clock step.
DRIFT_ALLOWANCE_S = 1e-3


@dataclass(frozen=True)
class ClockSample:
    """One exchange: t1 request sent and t4 reply received (ground clock), t2 request received
    and t3 reply sent (node clock), s."""

    t1: float
    t2: float
    t3: float
    t4: float

    @property
    def offset_s(self) -> float:
        return 0.5 * ((self.t2 - self.t1) + (self.t3 - self.t4))

    @property
    def round_trip_s(self) -> float:
        return (self.t4 - self.t1) - (self.t3 - self.t2)


@dataclass(frozen=True)
class ClockOffset:
    """The estimate: node clock minus ground clock (s), the bound on its error (s, half the
    chosen exchange's round trip), that round trip, how many exchanges were made, and when
    (ground clock) the chosen one completed."""

    offset_s: float
    uncertainty_s: float
    round_trip_s: float
    exchanges: int
    t_measured: float

    def to_ground(self, t_node: float) -> float:
        """A node-clock time on the ground station's clock."""
        return t_node - self.offset_s

    def document(self) -> dict:
        return {"offset_s": self.offset_s, "uncertainty_s": self.uncertainty_s,
                "round_trip_s": self.round_trip_s, "exchanges": self.exchanges}


class OffsetFilter:
    """The minimum-round-trip exchange of the last `window`. An exchange whose offset cannot
    be the estimate's (their bounds, and the drift allowance, apart) means a clock stepped
    (an NTP step, a Pi without a real-time clock setting its time): the window restarts from
    it, counted in `steps`."""

    def __init__(self, window: int = WINDOW) -> None:
        self._samples: deque[ClockSample] = deque(maxlen=window)
        self.exchanges = 0
        self.steps = 0

    def add(self, sample: ClockSample) -> ClockOffset | None:
        """Take one exchange; the estimate after it (None for an impossible one: a negative
        round trip means a clock stepped mid-exchange)."""
        if sample.round_trip_s < 0:
            return None
        current = self.estimate()
        if current is not None and abs(sample.offset_s - current.offset_s) > (
                0.5 * sample.round_trip_s + current.uncertainty_s + DRIFT_ALLOWANCE_S):
            self._samples.clear()
            self.steps += 1
        self._samples.append(sample)
        self.exchanges += 1
        return self.estimate()

    def estimate(self) -> ClockOffset | None:
        if not self._samples:
            return None
        best = min(self._samples, key=lambda s: s.round_trip_s)
        return ClockOffset(best.offset_s, 0.5 * best.round_trip_s, best.round_trip_s,
                           self.exchanges, best.t4)


class ClockServer:
    """The node's end: answers each request on `address` (ROUTER bind) with its clock's times
    of receipt and reply, from a daemon thread. `port` is the port bound (announced to the
    ground station in every message of the node; None on a transport without ports)."""

    def __init__(self, address: str, clock: Callable[[], float], context) -> None:
        import zmq

        self._zmq, self.clock = zmq, clock
        self.socket = context.socket(zmq.ROUTER)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.bind(address)
        endpoint = self.socket.getsockopt(zmq.LAST_ENDPOINT).decode()
        port = endpoint.rsplit(":", 1)[1]
        self.port: int | None = int(port) if port.isdigit() else None  # inproc, ipc: none
        self.requests = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="clock-server", daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        zmq = self._zmq
        poller = zmq.Poller()
        poller.register(self.socket, zmq.POLLIN)
        while not self._stop.is_set():
            try:
                if not poller.poll(100):
                    continue
                identity, request = self.socket.recv_multipart(zmq.NOBLOCK)[:2]
            except (zmq.ZMQError, ValueError):
                continue  # closed under us, or a malformed request
            t2 = self.clock()
            try:
                seq = json.loads(request)["seq"]
            except (ValueError, KeyError, TypeError):
                continue
            reply = {"seq": seq, "t2": t2}
            reply["t3"] = self.clock()
            try:
                self.socket.send_multipart([identity, json.dumps(reply).encode()], zmq.NOBLOCK)
            except zmq.ZMQError:
                continue
            self.requests += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.socket.close()


class ClockClient:
    """The ground station's end: asks the node at `address` (DEALER connect) every
    `period_s`, stamping with `clock` (the ground station's wall clock, s); `offset` is the
    newest estimate (None until the first exchange completes)."""

    def __init__(self, address: str, clock: Callable[[], float] = time.time, context=None,
                 period_s: float = PERIOD_S, window: int = WINDOW) -> None:
        import zmq

        self._zmq, self.clock, self.period_s = zmq, clock, period_s
        self._context = context or zmq.Context.instance()
        self.address = address
        self.filter = OffsetFilter(window)
        self.offset: ClockOffset | None = None
        self.lost = 0
        self._stop = threading.Event()
        self._first = threading.Event()
        self._thread = threading.Thread(target=self._run, name="clock-client", daemon=True)
        self._thread.start()

    def wait_first(self, timeout_s: float) -> bool:
        """Wait for the first estimate; whether there is one."""
        return self._first.wait(timeout_s)

    def _run(self) -> None:
        zmq = self._zmq
        socket = self._context.socket(zmq.DEALER)
        socket.setsockopt(zmq.LINGER, 0)
        socket.connect(self.address)
        poller = zmq.Poller()
        poller.register(socket, zmq.POLLIN)
        seq = 0
        try:
            while not self._stop.is_set():
                seq += 1
                t1 = self.clock()
                socket.send(json.dumps({"seq": seq}).encode())
                if self._await_reply(socket, poller, seq, t1):
                    self._stop.wait(max(0.0, self.period_s - (self.clock() - t1)))
        finally:
            socket.close()

    def _await_reply(self, socket, poller, seq: int, t1: float) -> bool:
        """Read replies until the one to `seq` (older ones, late, are dropped); False when
        stopped or it never came."""
        deadline = t1 + REPLY_TIMEOUT_S
        while not self._stop.is_set():
            if not poller.poll(max(0, int(1000 * (deadline - self.clock())))):
                self.lost += 1
                return True
            raw = socket.recv()
            t4 = self.clock()
            try:
                reply = json.loads(raw)
                if reply["seq"] != seq:
                    continue
                sample = ClockSample(t1, float(reply["t2"]), float(reply["t3"]), t4)
            except (ValueError, KeyError, TypeError):
                continue
            estimate = self.filter.add(sample)
            if estimate is not None:
                self.offset = estimate
                self._first.set()
            return True
        return False

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
