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
