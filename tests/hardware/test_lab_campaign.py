"""`swarmhive campaign --backend cflib`: Table I in the lab, flown against the software-in-the-
loop world (its own processes, motion capture over ZeroMQ, the camera node) through cflib."""

from __future__ import annotations

import json
import os
import signal
import threading
from importlib import resources

import jsonschema
import numpy as np
import pytest
import yaml

pytest.importorskip("cflib")
pytest.importorskip("zmq")

from swarmhive.cli import main  # noqa: E402
from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.experiments.campaign import plan_jobs, scenario_for_speed  # noqa: E402
from swarmhive.experiments.lab_campaign import (  # noqa: E402
    LabCampaignRequest,
    flight_log_name,
    lab_order,
    run_lab_campaign,
)
from swarmhive.experiments.report_folder import Interrupted  # noqa: E402
from swarmhive.logs.log_reader import read_flight_log  # noqa: E402
from swarmhive.logs.replay import replay_flight  # noqa: E402
from swarmhive.sitl import SitlProcesses  # noqa: E402
from tests.hardware.conftest import free_base_port, time_bound  # noqa: E402
from tests.hardware.sitl_truth import wait_at_rest  # noqa: E402

START = np.array([[-2.5, 0.0, 0.0], [-2.5, 0.4, 0.0], [-2.5, -0.4, 0.0]])  # m
SPEED = 0.3  # m/s: the robot circles (2 m radius), so the platform frame turns under the pad
# The scorer's touchdown point against the world's: both drone and pad from the same frames,
# 1 mm of noise each, medians over 0.3 s.
AGREE_M = 0.005


@pytest.fixture
def time_limit():
    """Two interpreters started, four missions and the flights back between them."""
    with time_bound(240.0):
        yield



@pytest.mark.slow
def test_a_lab_campaign_scores_landings_as_the_world_saw_them_and_keeps_them_on_ctrl_c(
        tmp_path):
    """Three trials planned: two fly and land; Ctrl-C three seconds into the third lands the
    swarm, drops that trial and writes the report of the two. `--resume` then flies the
    swarm back to its starts from where Ctrl-C landed it and flies the third alone."""
    scenario = load_scenario("circle")
    world = scenario_for_speed(scenario, SPEED)  # the robot the operator set going
    out = tmp_path / "lab"
    paused, truths = [], []

    def pause(job, number, total):
        paused.append((number, total))
        if number == 3:  # the operator's Ctrl-C, in flight
            threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGINT)).start()

    with SitlProcesses(world, seed=3, start_positions=START, base_port=free_base_port(3)) as sitl:
        swarm_file = tmp_path / "crazyflies.yaml"
        swarm_file.write_text(yaml.safe_dump(sitl.crazyflies_document()))
        request = LabCampaignRequest(scenario, ["paper"], [SPEED], 3, 0, out, swarm_file,
                                     f"zmq:{sitl.mocap_address}", sitl.camera_address)
        with pytest.raises(Interrupted, match="2 of 3 trials kept"):
            run_lab_campaign(request, quiet=True, pause=pause,
                             on_trial=lambda record, n, total: truths.append(wait_at_rest(sitl)))
        after = wait_at_rest(sitl, "LANDED_FLOOR")
        interrupted = json.loads((out / "results.json").read_text())
        kept = (out / "trials.jsonl").read_text().splitlines()
        logs_kept = sorted(path.name for path in out.glob("flight_*.mcap"))
        resumed = run_lab_campaign(LabCampaignRequest.from_folder(out), quiet=True,
                                   pause=lambda job, n, total: paused.append((n, total)),
                                   on_trial=lambda record, n, total: truths.append(
                                       wait_at_rest(sitl)))
    assert paused == [(1, 3), (2, 3), (3, 3), (3, 3)], "the operator's pause before each trial"
    assert after["server_error"] is None
    # Ctrl-C landed the swarm where it was (on the floor), motors stopped, not locked
    assert after["status"] == ["LANDED_FLOOR"] * 3, after["status"]
    assert not any(after["locked"]) and not any(after["flying"])
    assert interrupted["config"]["backend"] == "cflib" and interrupted["config"]["trials"] == 3
    assert len(interrupted["trials"]) == 2 and len(kept) == 2
    # The resume kept the two trials as written and added the third.
    lines = (out / "trials.jsonl").read_text().splitlines()
    assert lines[:2] == kept and len(lines) == 3 and len(truths) == 3
    # Each kept trial's flight log beside it, the dropped one's nowhere (nor a scratch folder),
    # each log what `swarmhive replay` reruns to the same commands and phases.
    jobs = plan_jobs(["paper"], [SPEED], 3, 0)
    assert logs_kept == sorted(flight_log_name(job) for job in jobs[:2])
    assert sorted(p.name for p in out.glob("flight_*.mcap")) == sorted(
        flight_log_name(job) for job in jobs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crazyflies.yaml", "lab"]
    for job, line in zip(jobs, lines, strict=True):
        replayed = replay_flight(read_flight_log(out / flight_log_name(job)))
        assert replayed.first_divergence is None, (job, replayed.first_divergence)
        assert [p.phase for p in replayed.phases_logged] == [
            p["phase"] for p in json.loads(line)["phases"]]
    results = json.loads((out / "results.json").read_text())
    assert results["trials"][:2] == interrupted["trials"]
    assert len(resumed["trials"]) == 3
    assert [t["seed"] for t in results["trials"]] == [
        job.seed for job in plan_jobs(["paper"], [SPEED], 3, 0)]
    table = (out / "table.md").read_text()
    assert "### Method `paper`" in table and "| trials | 3 |" in table
    schema = json.loads(resources.files("swarmhive.schemas").joinpath("trial.schema.json")
                        .read_text())
    compared = 0
    for trial, truth in zip(results["trials"], truths, strict=True):
        jsonschema.validate(trial, schema)
        context = {"outcome": trial["outcome"], "overruns": trial["tick_overruns"],
                   "world": truth["status"], "safety": trial["safety_events"]}
        measured = trial["platform_tracked"]["measured_speed_mps"]
        assert measured == pytest.approx(SPEED, rel=0.1), context  # what the robot drove
        for drone, status, world_xy in zip(trial["drones"], truth["status"],
                                           truth["touchdown_xy"], strict=True):
            assert drone["landed"] == (status == "LANDED_PAD"), (drone["name"], context)
            if drone["landed"]:
                assert np.isfinite(drone["landing_error_m"])
                np.testing.assert_allclose(drone["touchdown_xy"], world_xy, atol=AGREE_M)
                compared += 1
        assert trial["success"] == (trial["outcome"] == "landed" and all(
            d["landing_error_m"] <= 0.15 for d in trial["drones"]))
    # A loaded machine can make a real-time trial abort; one must land to be compared.
    assert compared >= 3, [t["outcome"] for t in results["trials"]]
    rows = {r["drone"]: r for r in results["summary"]}
    assert rows["mean"]["rmse_cm"] is not None and np.isfinite(rows["mean"]["rmse_cm"])


def test_the_lab_flies_each_speed_once_and_every_method_side_by_side():
    jobs = lab_order(plan_jobs(["paper", "predictive"], [0.0, 0.5], 2, 7), [0.0, 0.5])
    assert [(j.speed_mps, j.index, j.method) for j in jobs] == [
        (0.0, 0, "paper"), (0.0, 0, "predictive"), (0.0, 1, "paper"), (0.0, 1, "predictive"),
        (0.5, 0, "paper"), (0.5, 0, "predictive"), (0.5, 1, "paper"), (0.5, 1, "predictive")]
    assert len({j.key for j in jobs}) == 8


def _swarm_file(folder, platform: bool = True):
    document = {"robots": {
        name: {"uri": f"udp://127.0.0.1:{1 + k}", "type": "crazyflie21", "role": role,
               "initial_position": [0.0, 0.3 * k, 0.0]}
        for k, (name, role) in enumerate([("leader", "leader"), ("follower_2L", "follower"),
                                          ("follower_3R", "follower")])},
        "robot_types": {"crazyflie21": {"vehicle": "crazyflie21"}}}
    if platform:
        document["platform"] = {"rigid_body": "robot"}
    path = folder / "swarm.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize(("args", "field"), [
    (["--dask", "local"], "--dask"),
    (["--workers", "2"], "--workers"),
    (["--faults", "mocap"], "--faults"),
    (["--pause-s", "-1"], "--pause-s"),
    (["--pause-s", "nan"], "--pause-s"),
    (["--no-crazyflies"], "--crazyflies"),
    (["--no-mocap"], "--mocap"),
    (["--no-platform"], "--crazyflies: "),
    (["--backend", "sim"], "--crazyflies: only with --backend cflib"),
])
def test_bad_lab_campaign_arguments_exit_2_with_one_line(tmp_path, capsys, args, field):
    out = tmp_path / "lab"
    swarm = _swarm_file(tmp_path, platform="--no-platform" not in args)
    command = ["campaign", "--out", str(out), "--backend", "cflib", "--trials", "1",
               "--speeds", "0"]
    if "--no-crazyflies" not in args:
        command += ["--crazyflies", str(swarm)]
    if "--no-mocap" not in args:
        command += ["--mocap", "zmq:tcp://127.0.0.1:9"]
    command += [a for a in args if not a.startswith("--no-")]
    assert main(command) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and field in err, err
    assert not out.exists()


def _lab_folder(tmp_path):
    """A lab campaign's folder as its first trial leaves it: campaign.json, trials.jsonl."""
    out = tmp_path / "lab"
    out.mkdir()
    request = LabCampaignRequest(load_scenario(), ["paper"], [0.0], 2, 0, out,
                                 _swarm_file(tmp_path), "zmq:tcp://127.0.0.1:9")
    (out / "campaign.json").write_text(json.dumps(request.document()))
    (out / "trials.jsonl").write_text("")
    return out


def test_a_lab_campaign_saves_what_a_resume_needs(tmp_path):
    out = _lab_folder(tmp_path)
    request = LabCampaignRequest.from_folder(out, mocap="zmq:tcp://10.0.0.5:7777")
    assert request.resume and request.trials == 2 and request.methods == ["paper"]
    assert request.crazyflies == tmp_path / "swarm.yaml"
    assert request.mocap == "zmq:tcp://10.0.0.5:7777"  # how to reach the lab today: given


@pytest.mark.parametrize(("args", "edit", "field"), [
    (["--backend", "sim"], None, "flown with --backend cflib"),
    (["--backend", "cflib", "--crazyflies", "other.yaml"], None, "--crazyflies other.yaml"),
    (["--backend", "cflib", "--trials", "5"], None, "--trials 5 does not match"),
    (["--backend", "cflib", "--workers", "2"], None, "--workers"),
    (["--backend", "cflib"], ("trials", 3), "does not match its request hash"),
    (["--backend", "cflib"], ("backend", None), "does not match its request hash"),
    (["--backend", "cflib"], ("mocap", 5), "mocap is missing or of the wrong type"),
])
def test_a_lab_resume_that_cannot_be_exits_2_with_one_line(tmp_path, capsys, args, edit,
                                                            field):
    out = _lab_folder(tmp_path)
    if edit is not None:
        document = json.loads((out / "campaign.json").read_text())
        document[edit[0]] = edit[1]
        if edit[0] == "mocap":  # a well-formed hash, a field of the wrong type
            from swarmhive.experiments.journal import request_sha256
            document["request_sha256"] = request_sha256(document)
        (out / "campaign.json").write_text(json.dumps(document))
    before = sorted(p.name for p in out.iterdir())
    assert main(["campaign", "--resume", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and field in err, err
    assert sorted(p.name for p in out.iterdir()) == before  # nothing written


def test_a_simulated_campaign_is_not_resumed_in_the_lab(tmp_path, capsys):
    from swarmhive.experiments.run_campaign import CampaignRequest

    out = tmp_path / "sim"
    out.mkdir()
    CampaignRequest(load_scenario(), ["paper"], [0.0], 2, 0, out).save()
    assert main(["campaign", "--resume", str(out), "--backend", "cflib"]) == 2
    err = capsys.readouterr().err.strip()
    assert "flown with the simulator" in err and "\n" not in err, err
