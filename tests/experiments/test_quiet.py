"""`fly --quiet` prints nothing (no progress bar, no table); without it the table is printed.
A 0.2 s mission (it aborts at once) keeps this fast."""

from __future__ import annotations

from swarmhive.cli import main

SHORT = ["--set", "mission.time_limit_s=0.2", "--set", "mission.abort_landing_margin_s=0"]


def test_fly_quiet_prints_nothing_and_a_plain_fly_prints_its_table(tmp_path, capfd):
    assert main(["fly", "--out", str(tmp_path / "quiet"), "--quiet", *SHORT]) == 0
    captured = capfd.readouterr()
    assert (captured.out, captured.err) == ("", "")
    assert (tmp_path / "quiet" / "trial.json").exists()
    assert main(["fly", "--out", str(tmp_path / "loud"), *SHORT]) == 0
    captured = capfd.readouterr()
    assert "follower_3R" in captured.out + captured.err  # the per-drone table
