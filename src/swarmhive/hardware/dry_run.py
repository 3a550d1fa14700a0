"""Dry run: connect and check everything a flight needs, without arming anything.

Checks, each one line in the report: every radio link answers and streams its log; every
battery (pm.vbat, V) is above its `voltage_warning` from the swarm file; every drone's rigid
body is in the motion-capture frames; the leader's camera stream is alive (any message,
detection or heartbeat) and its clock measured (its clock server answers: a firewall that
lets the stream through but not the port after it would hold every detection back); with the
swarm file's `platform:`, the robot's rigid body is in the scorer's frames. Nothing is armed
and no setpoint is sent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str

    def line(self) -> str:
        return f"[{'ok' if self.ok else 'FAIL'}] {self.name}: {self.detail}"


@dataclass(frozen=True)
class DryRunReport:
    checks: list[Check]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def text(self) -> str:
        return "\n".join(c.line() for c in self.checks)


def dry_run(backend, wait_s: float = 2.0, scorer=None) -> DryRunReport:
    """Watch `backend` (a connected CflibBackend, not flying) for `wait_s` and report;
    `scorer` (hardware.platform_scoring.PlatformScorer): also the robot's body."""
    assert not backend.safety.flying, "dry run on a flying swarm"
    deadline = time.monotonic() + wait_s
    valid_seen = np.zeros(len(backend.links), dtype=bool)
    frames = platform_frames = 0
    while time.monotonic() < deadline:
        obs = backend.advance(backend.now() + 0.05)
        for frame in obs.mocap:
            frames += 1
            valid_seen |= frame.valid
        if scorer is not None:
            platform_frames += sum(bool(f.valid[-1]) for f in scorer.poses.poll())
    checks = []
    link_ok = backend.link_ok()
    for link, ok in zip(backend.links, link_ok, strict=True):
        entry = link.entry
        checks.append(Check(f"link {entry.name}", bool(ok),
                            f"{entry.uri} {'streaming' if ok else 'silent or lost'}"))
        vbat = link.vbat_v
        battery_ok = bool(np.isfinite(vbat) and vbat >= entry.voltage_warning_v)
        checks.append(Check(f"battery {entry.name}", battery_ok,
                            f"{vbat:.2f} V (warning below {entry.voltage_warning_v:.2f} V)"))
    if backend.poses is None:
        checks.append(Check("motion capture", False, "no motion-capture source configured"))
    else:
        missing = [k.entry.rigid_body for k, seen in zip(backend.links, valid_seen, strict=True)
                   if not seen]
        checks.append(Check("motion capture", frames > 0 and not missing,
                            f"{frames} frames in {wait_s:.1f} s"
                            + (f"; rigid bodies not seen: {', '.join(missing)}" if missing else
                               "; every rigid body seen")))
    if scorer is not None:
        body = scorer.body.rigid_body
        checks.append(Check(f"platform {body}", platform_frames > 0,
                            f"{platform_frames} frames of rigid body {body!r} in {wait_s:.1f} s"
                            + ("" if platform_frames else " (is the robot tracked?)")))
    receiver = backend.detections
    if receiver is None:
        checks.append(Check("leader camera", False, "no camera stream configured"))
    else:
        checks.append(_camera_check(receiver))
    return DryRunReport(checks)


def _camera_check(receiver) -> Check:
    detail = f"{receiver.messages_received} messages received"
    if receiver.messages_received == 0:
        return Check("leader camera", False, detail)
    if receiver.clock_client is None:
        return Check("leader camera", True, detail + "; no clock server announced: its clock "
                                                     "is taken as this one's")
    offset = receiver.clock_offset
    if offset is None:
        return Check("leader camera", False, detail + f"; its clock server at "
                                                      f"{receiver.clock_client.address} does "
                                                      "not answer")
    return Check("leader camera", True, detail + f"; clock offset {1e3 * offset.offset_s:+.2f} "
                                                 f"ms within {1e3 * offset.uncertainty_s:.2f} ms")
