"""`swarmhive report DIR...`: the results tables of finished campaigns, regenerated."""

import json

from swarmhive.cli import main


def _results(folder, scenario, speeds, rmse):
    folder.mkdir()
    summary = [{"method": "paper", "platform_speed_mps": v, "drone": drone, "rmse_cm": rmse,
                "success_rate": 1.0, "trials": 10, "collisions": 0, "min_separation_m": 0.05,
                "errors": 0}
               for v in speeds for drone in ("leader", "follower_2L", "follower_3R", "mean")]
    config = {"scenario": scenario, "methods": ["paper"], "speeds": speeds, "trials": 10,
              "seed": 100, "faults": None}
    (folder / "results.json").write_text(json.dumps({"config": config, "trials": [],
                                                     "summary": summary}))


def test_report_prints_each_campaigns_table_and_its_command(tmp_path, capsys):
    _results(tmp_path / "a", "paper", [0.0, 1.5], 4.25)
    _results(tmp_path / "b", "circle", [1.0], 7.5)
    assert main(["report", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    text = capsys.readouterr().out
    assert "swarmhive campaign --scenario paper --speeds 0,1.5 --methods paper --trials 10 " \
           "--seed 100" in text
    assert "| leader | 4.25 (3.97) | 4.25 (8.56) |" in text  # ours beside the paper's Table I
    assert "## `circle`" in text and "| mean | 7.50 |" in text
    out = tmp_path / "tables.md"
    assert main(["report", str(tmp_path / "a"), "--out", str(out)]) == 0
    assert out.read_text().startswith("## `paper`")


def test_a_lab_campaigns_command_says_it_flew_in_the_lab(tmp_path, capsys):
    _results(tmp_path / "lab", "paper", [0.5], 6.0)
    path = tmp_path / "lab" / "results.json"
    document = json.loads(path.read_text())
    document["config"].update(backend="cflib", crazyflies="lab.yaml", mocap="vicon:10.0.0.5",
                              camera="tcp://pi:5556")
    path.write_text(json.dumps(document))
    assert main(["report", str(tmp_path / "lab")]) == 0
    assert ("--seed 100 --backend cflib --crazyflies lab.yaml --mocap vicon:10.0.0.5 "
            "--camera tcp://pi:5556") in capsys.readouterr().out


def test_report_on_a_folder_without_results_is_one_line_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "results.json" in err


def test_report_out_in_a_missing_folder_or_on_a_folder_is_one_line_exit_2(tmp_path, capsys):
    _results(tmp_path / "a", "paper", [0.0], 4.25)
    for out, problem in ((tmp_path / "nope" / "tables.md", "does not exist"),
                         (tmp_path / "a", "is a folder")):
        assert main(["report", str(tmp_path / "a"), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--out" in err and problem in err, err
    assert not (tmp_path / "nope").exists()


def _trial(seed, speed, errors_m):
    names = ("leader", "follower_2L", "follower_3R")
    return {"method": "paper", "platform_speed_mps": speed, "seed": seed, "outcome": "landed",
            "collisions": 0, "min_separation_m": 0.05,
            "drones": [{"name": n, "landed": True, "landing_error_m": e}
                       for n, e in zip(names, errors_m, strict=True)]}


def _campaign(folder, base_seed, trials, scenario="paper"):
    from swarmhive.experiments.metrics import summarise

    folder.mkdir()
    config = {"scenario": scenario, "methods": ["paper"], "speeds": [0.0], "trials": len(trials),
              "seed": base_seed, "faults": None}
    (folder / "results.json").write_text(json.dumps(
        {"config": config, "trials": trials, "summary": summarise(trials)}))


def test_pool_is_one_table_over_every_campaigns_trials(tmp_path, capsys):
    # Base seed 1: every drone 3 cm off; base seed 2: 4 cm, and one drone of one trial 20 cm
    # off. Pooled, each drone's RMSE is over both campaigns' landings, and 1 of 4 trials fails.
    _campaign(tmp_path / "s1", 1, [_trial(1_000_000, 0.0, [0.03] * 3),
                                   _trial(1_000_001, 0.0, [0.03] * 3)])
    _campaign(tmp_path / "s2", 2, [_trial(2_000_000, 0.0, [0.04] * 3),
                                   _trial(2_000_001, 0.0, [0.20, 0.04, 0.04])])
    assert main(["report", "--pool", str(tmp_path / "s1"), str(tmp_path / "s2")]) == 0
    text = capsys.readouterr().out
    assert "pooled over base seeds 1, 2 (4 trials)" in text
    assert "--trials 2 --seed 1" in text and "--trials 2 --seed 2" in text
    leader = (2 * 0.03**2 + 0.04**2 + 0.20**2) / 4
    assert f"| leader | {100 * leader ** 0.5:.2f} (3.97) |" in text
    assert f"| follower_2L | {100 * ((2 * 0.03**2 + 2 * 0.04**2) / 4) ** 0.5:.2f} (4.83) |" in text
    assert "| success rate (landed, all within 15 cm) | 75 % |" in text
    assert "| trials | 4 |" in text


def test_pool_refuses_other_scenarios_and_a_seed_given_twice(tmp_path, capsys):
    _campaign(tmp_path / "a", 1, [_trial(1_000_000, 0.0, [0.03] * 3)])
    _campaign(tmp_path / "b", 2, [_trial(2_000_000, 0.0, [0.03] * 3)], scenario="circle")
    _campaign(tmp_path / "c", 1, [_trial(1_000_000, 0.0, [0.03] * 3)])
    for other, problem in (("b", "differ in scenario"), ("c", "base seed given twice")):
        assert main(["report", "--pool", str(tmp_path / "a"), str(tmp_path / other)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--pool" in err and problem in err, err
