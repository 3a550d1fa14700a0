"""`swarmhive campaign` end to end: outputs, executors that agree, failures that are data."""

import json

import pytest

from swarmhive.cli import main
from swarmhive.config import load_scenario
from swarmhive.experiments import campaign as campaign_module
from swarmhive.experiments.campaign import run_campaign
from swarmhive.experiments.metrics import summarise


def _comparable(trials: list[dict]) -> list[dict]:
    """Trials without the one field that differs between runs: wall-clock time."""
    return [{k: v for k, v in t.items() if k != "wall_time_s"} for t in trials]


@pytest.mark.slow
def test_small_campaign_through_the_cli_writes_every_output(tmp_path, validate, capsys):
    out = tmp_path / "camp"
    code = main(["campaign", "--speeds", "0,1.0", "--trials", "2", "--workers", "2",
                 "--out", str(out)])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    validate(results, "results")
    for trial in results["trials"]:
        validate(trial, "trial")
    assert len(results["trials"]) == 4
    assert {r["platform_speed_mps"] for r in results["summary"]} == {0.0, 1.0}
    assert all(r["success_rate"] == 1.0 for r in results["summary"])
    table = (out / "table.md").read_text()
    assert "| leader | " in table and "(3.97)" in table and "(8.21)" in table
    assert "success rate" in table and "collisions" in table
    for figure in ("rmse.png", "trajectories_0.png", "trajectories_1.png"):
        assert (out / figure).stat().st_size > 10_000, figure
    lines = (out / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 4
    printed = capsys.readouterr().out
    assert "landing RMSE" in printed


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_trials_as_the_local_pool(tmp_path):
    scenario = load_scenario()
    local = run_campaign(scenario, ["paper"], [0.5], 2, 5, tmp_path / "local", workers=2,
                         trajectories=False)
    dask = run_campaign(scenario, ["paper"], [0.5], 2, 5, tmp_path / "dask", workers=2,
                        dask="local", trajectories=False)
    assert _comparable(local["trials"]) == _comparable(dask["trials"])
    assert local["summary"] == dask["summary"]


def test_a_trial_that_raises_is_recorded_and_the_campaign_completes(tmp_path, monkeypatch,
                                                                    validate):
    from swarmhive.experiments import trial as trial_module

    real = trial_module.run_trial

    def flaky(scenario, method, seed, **kwargs):
        if seed % 2 == 1:
            raise RuntimeError("motor driver fault injected by the test")
        return real(scenario, method, seed, **kwargs)

    monkeypatch.setattr(trial_module, "run_trial", flaky)
    scenario = load_scenario()
    document = run_campaign(scenario, ["paper"], [0.0], 2, 0, tmp_path, workers=1,
                            trajectories=False)
    outcomes = [t["outcome"] for t in document["trials"]]
    assert outcomes == ["landed", "error"]
    failed = document["trials"][1]
    assert "motor driver fault" in failed["error"] and failed["seed"] == 1
    validate(failed, "trial")
    summary = summarise(document["trials"])
    assert summary[0]["success_rate"] == 0.5 and summary[0]["errors"] == 1


def test_seeds_are_shared_by_methods_and_differ_by_speed_and_trial():
    jobs = campaign_module.plan_jobs(["paper", "predictive"], [0.0, 1.5], 3, 7)
    seeds = {(j.method, j.speed_mps, j.index): j.seed for j in jobs}
    assert seeds[("paper", 1.5, 2)] == seeds[("predictive", 1.5, 2)]
    assert len({s for (m, _, _), s in seeds.items() if m == "paper"}) == 6


def test_every_trial_seed_of_the_largest_campaign_allowed_is_distinct():
    from swarmhive.cli import MAX_TRIALS

    speeds = [0.0, 0.5, 1.0, 1.5]
    jobs = campaign_module.plan_jobs(["paper"], speeds, MAX_TRIALS, 3)
    assert len({j.seed for j in jobs}) == len(speeds) * MAX_TRIALS
    other_base = campaign_module.plan_jobs(["paper"], speeds, MAX_TRIALS, 4)
    assert not {j.seed for j in jobs} & {j.seed for j in other_base}


@pytest.mark.parametrize("args, field", [
    (["--speeds", "0,fast"], "--speeds"),
    (["--speeds", "-1"], "--speeds"),
    (["--trials", "0"], "--trials"),
    (["--trials", "1001"], "--trials"),
    (["--methods", "paper,magic"], "--method"),
    (["--workers", "-3"], "--workers"),
])
def test_bad_campaign_arguments_exit_2_with_one_line(tmp_path, capsys, args, field):
    out = tmp_path / "camp"
    assert main(["campaign", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and field in err
    assert not out.exists()


def test_resume_of_a_folder_that_is_no_campaign_is_refused(tmp_path, capsys):
    assert main(["campaign", "--resume", str(tmp_path)]) == 2
    assert "not a campaign folder" in capsys.readouterr().err


def test_the_local_pool_recycles_its_workers_and_runs_every_trial_once():
    """Workers are replaced every `tasks_per_worker` trials (rounds of fresh pools): here one
    trial per worker, so 5 trials on 2 workers take 3 pools. CPython 3.11's own
    max_tasks_per_child hung once all workers reached it together (at 200 trials)."""
    from swarmhive.experiments.campaign import plan_jobs, run_local

    scenario = load_scenario().with_overrides(**{"start.distance_behind_m": [1.0, 1.0]})
    jobs = plan_jobs(["paper"], [0.0], 5, 0, None)
    done = []
    run_local(scenario.model_dump(mode="json"), jobs, done.append, workers=2,
              trajectory_keys=set(), tasks_per_worker=1)
    assert sorted(r["seed"] for r in done) == sorted(j.seed for j in jobs)
    assert all(r["outcome"] == "landed" for r in done)
    assert len({r["_worker_pid"] for r in done}) >= 3  # three rounds, fresh processes each
