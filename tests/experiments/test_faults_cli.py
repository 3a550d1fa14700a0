"""Every CLI command with bad arguments: one line naming what is wrong, exit 2, nothing written."""

import json

import pytest

from swarmhive.cli import main


def _paper_with(tmp_path, extra: str):
    from swarmhive.config import default_scenario_text

    path = tmp_path / f"bad{len(list(tmp_path.iterdir()))}.yaml"
    path.write_text(default_scenario_text() + extra)
    return path


@pytest.mark.parametrize("args, names", [
    (["campaign", "--faults", "nosuch", "--trials", "1"], "--faults: unknown profile 'nosuch'"),
    (["campaign", "--speeds", "2.5", "--trials", "1"], "robot.path.speed_mps: 2.5 m/s"),
    (["campaign", "--trials", "abc"], "Invalid value for '--trials'"),
    (["campaign", "--speeds", "fast"], "--speeds"),
    (["campaign", "--methods", "paper,nosuch"], "--method: unknown method 'nosuch'"),
    (["campaign", "--workers", "-1"], "--workers"),
    (["campaign", "--workers", "100000"], "--workers: must be from 0 (all cores) to 256"),
    (["campaign", "--bogus", "1"], "No such option: --bogus"),
    (["fly", "--speed", "2.5"], "robot.path.speed_mps: 2.5 m/s"),
    (["fly", "--seed", "x"], "Invalid value for '--seed'"),
    (["fly", "--method", "nosuch"], "--method: unknown method"),
    (["fly", "--backend", "nosuch"], "Invalid value for '--backend'"),
    (["fly", "--scenario", "{missing}"], "cannot read the file"),
    (["fly", "--scenario", "{pad}"], "pad: pad radius 0.200 m is too small"),
    (["fly", "--scenario", "{typo}"], "faults.frame_drop_probability: unknown key"),
    (["fly", "--scenario", "{mass}"], "vehicles.follower.mass_kg"),
])
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, args, names):
    out = tmp_path / "out"
    files = {"{missing}": str(tmp_path / "missing.yaml"),
             "{pad}": str(_paper_with(tmp_path, "pad:\n  radius_m: 0.2\n")),
             "{typo}": str(_paper_with(tmp_path, "faults:\n  frame_drop_probability: 0.1\n")),
             "{mass}": None}
    if "{mass}" in args:
        import yaml

        from swarmhive.config import default_scenario_text

        document = yaml.safe_load(default_scenario_text())
        vehicle = next(iter(document["vehicles"]))
        names = f"vehicles.{vehicle}.mass_kg"
        document["vehicles"][vehicle]["mass_kg"] = -0.03
        path = tmp_path / "mass.yaml"
        path.write_text(yaml.safe_dump(document))
        files["{mass}"] = str(path)
    argv = [files.get(a, a) for a in args] + ["--out", str(out)]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("swarmhive: error: ") and err.count("\n") == 1, err
    assert names in err
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("args", [
    ["scenario", "check"],
    ["scenario", "check", "/nonexistent/s.yaml"],
    ["scenario", "show", "--scenario", "/nonexistent/s.yaml"],
    ["vision-sweep"],
    ["vision-sweep", "--out", "x", "--seed", "one"],
    ["nosuch-command"],
    ["campaign", "--resume", "/nonexistent/campaign"],
])
def test_other_commands_with_bad_arguments_exit_2(capsys, args):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("swarmhive: error: ") and err.count("\n") == 1, err


def test_resume_of_a_damaged_campaign_file_is_refused_and_nothing_written(tmp_path, capsys):
    folder = tmp_path / "camp"
    folder.mkdir()
    (folder / "campaign.json").write_text(json.dumps({"methods": ["paper"]}))
    assert main(["campaign", "--resume", str(folder)]) == 2
    assert "is damaged" in capsys.readouterr().err
    assert sorted(p.name for p in folder.iterdir()) == ["campaign.json"]
