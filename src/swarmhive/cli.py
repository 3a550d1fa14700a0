"""The `swarmhive` command line: fly, campaign, replay, scenario, vision-sweep.

Exit codes (docs/outputs.md): 0 for a run that completed, whatever the landing outcome;
2 for bad input, with one line naming what is wrong and nothing written; 1 for an internal
error. Options are checked before any output folder is created.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from swarmhive.config import Scenario, ScenarioError, default_scenario_text, load_scenario

# typer re-exports Abort and Exit at every version this project allows (typer>=0.12), but not
# UsageError, the base of click's command-line errors: newer typer carries its own copy of click
# (typer._click, where Abort no longer lives), older typer depends on click itself.
if TYPE_CHECKING:
    from typer._click.exceptions import UsageError
else:
    try:
        from typer._click.exceptions import UsageError
    except ImportError:  # pragma: no cover - typer before its vendored click
        from click.exceptions import UsageError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="SwarmHive: a drone swarm landing in formation on a moving robot.")
scenario_app = typer.Typer(no_args_is_help=True, help="Show or check scenario files.")
app.add_typer(scenario_app, name="scenario")
console = Console(stderr=True)


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        print(f"swarmhive {version('swarmhive')}")
        raise typer.Exit()


@app.callback()
def _options(version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="Print the installed version and exit.")] = False) -> None:
    """SwarmHive: a drone swarm landing in formation on a moving robot."""


class BadInput(Exception):
    """Bad input at the edge: printed as one line, exit code 2."""


def _load(path: Path | str | None) -> Scenario:
    try:
        return load_scenario(path)
    except ScenarioError as err:
        raise BadInput(str(err)) from None


def _apply_sets(scenario: Scenario, assignments: list[str] | None) -> Scenario:
    """`--set key.path=value` overrides (values read as YAML), validated like the file."""
    if not assignments:
        return scenario
    from swarmhive.config.loading import parse_yaml

    overrides = {}
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        if not sep or not key.strip():
            raise BadInput(f"--set: {assignment!r} is not KEY=VALUE (e.g. planner.xi=1.5)")
        # Read as a scenario file's values are: `2e-8` a number, no aliases, no deep nesting.
        try:
            overrides[key.strip()] = parse_yaml(text, f"--set: the value of {key.strip()}")
        except ScenarioError as err:
            raise BadInput(str(err)) from None
    try:
        return scenario.with_overrides(**overrides)
    except (KeyError, TypeError):
        raise BadInput(f"--set: no such scenario field in {', '.join(overrides)}") from None
    except ScenarioError as err:
        raise BadInput(str(err)) from None


SET_HELP = "Override a scenario field, e.g. --set planner.xi=1.5 (repeatable)."


def _check_out(out: Path) -> None:
    """The output folder can be made and written: it is a folder or does not exist yet, and
    a folder can be made in the nearest folder that exists on its path (tried, and removed
    at once: permissions alone do not say, e.g. for root on /sys)."""
    try:
        if out.exists() and not out.is_dir():
            raise BadInput(f"--out: {out} exists and is not a folder")
        existing = out
        while not existing.exists():
            if existing.is_symlink():
                raise BadInput(f"--out: {existing} is a broken link")
            if existing.parent == existing:
                break
            existing = existing.parent
        if not existing.is_dir():
            raise BadInput(f"--out: {existing} is a file, not a folder: {out} cannot be made")
    except OSError as err:  # e.g. a name too long
        raise BadInput(f"--out: {out}: {err.strerror}") from None
    try:
        probe = tempfile.mkdtemp(prefix=".swarmhive-out-check-", dir=existing)
    except OSError as err:
        raise BadInput(f"--out: cannot make a folder in {existing} ({err.strerror})") from None
    os.rmdir(probe)


def _check_seed(seed: int) -> None:
    if seed < 0:
        raise BadInput(f"--seed: must be 0 or more, got {seed}")


def _method(scenario: Scenario, method: str) -> str:
    if method not in scenario.methods:
        raise BadInput(f"--method: unknown method {method!r} (known: "
                       f"{', '.join(sorted(scenario.methods))})")
    return method


def _speed_override(scenario: Scenario, speed: float | None) -> Scenario:
    if speed is None:
        return scenario
    if not 0 <= speed <= 10:
        raise BadInput(f"--speed: {speed} m/s is outside 0 to 10 m/s")
    from swarmhive.experiments.campaign import scenario_for_speed

    try:
        return scenario_for_speed(scenario, speed)
    except ScenarioError as err:
        raise BadInput(str(err)) from None


@scenario_app.command("show")
def scenario_show(
    name: Annotated[str | None, typer.Argument(
        help="A shipped scenario (e.g. circle) or a file; default: the paper's.")] = None,
    scenario: Annotated[Path | None, typer.Option(help="Same as NAME, as an option.")] = None,
    resolved: Annotated[bool, typer.Option(
        "--resolved", help="Print every field, its bases applied, instead of the file.")] = False,
) -> None:
    """Print a scenario as YAML: the file as written (edit a copy), or with --resolved the full
    scenario it loads to."""
    if name is not None and scenario is not None:
        raise BadInput("scenario show: give NAME or --scenario, not both")
    source = name if name is not None else (str(scenario) if scenario is not None else None)
    loaded = _load(source)  # checked either way: never print a file that does not load
    if not resolved:
        sys.stdout.write(_scenario_text(source))
        return
    import yaml

    sys.stdout.write(yaml.safe_dump(loaded.model_dump(mode="json"), sort_keys=False))


def _scenario_text(source: str | None) -> str:
    from swarmhive.config import shipped_scenarios, shipped_text

    if source is None:
        return default_scenario_text()
    if not Path(source).exists() and source in shipped_scenarios():
        return shipped_text(source)
    from swarmhive.config.loading import read_scenario_file

    try:
        return read_scenario_file(Path(source))
    except ScenarioError as err:  # changed since it loaded
        raise BadInput(str(err)) from None


@scenario_app.command("check")
def scenario_check(path: Annotated[Path, typer.Argument(help="The scenario file to check.")]):
    """Validate a scenario file; prints `ok` or one line naming the field and the problem."""
    loaded = _load(path)
    print(f"ok: {loaded.name} ({len(loaded.drones)} drones)")


@app.command()
def fly(
    out: Annotated[Path, typer.Option(help="Folder for trial.json, trajectory.png, flight.mcap.")],
    scenario: Annotated[Path | None, typer.Option(help="Scenario YAML; default: the paper's.")]
    = None,
    speed: Annotated[float | None, typer.Option(help="Robot speed in m/s (overrides the "
                                                     "scenario).")] = None,
    method: Annotated[str, typer.Option(help="paper or predictive.")] = "paper",
    seed: Annotated[int, typer.Option(help="Trial seed: same seed, same trial.")] = 0,
    quiet: Annotated[bool, typer.Option(help="No progress bar, no table.")] = False,
    backend: Annotated[str, typer.Option(help="sim, or cflib for real Crazyflies.")] = "sim",
    crazyflies: Annotated[Path | None, typer.Option(help="cflib: the swarm file.")] = None,
    mocap: Annotated[str | None, typer.Option(help="cflib: TYPE:HOST of motion capture.")]
    = None,
    camera: Annotated[str | None, typer.Option(help="cflib: ZeroMQ address of the leader's "
                                                    "camera node.")] = None,
    dry_run: Annotated[bool, typer.Option(help="cflib: connect and check, never arm.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
) -> None:
    """Fly one trial with vision in the loop and report each drone's landing."""
    _check_seed(seed)
    loaded = _speed_override(_apply_sets(_load(scenario), set_), speed)
    _method(loaded, method)
    _check_out(out)
    if backend == "cflib":
        from swarmhive.hardware.cli import fly_hardware
        from swarmhive.logs.recorder import FlightLogFile

        # The flight log of a real flight: what `swarmhive replay` reruns.
        log_file = FlightLogFile(out, loaded, method)
        try:
            fly_hardware(loaded, method, out, crazyflies, mocap, camera, dry_run, quiet,
                         tick_sink=log_file)
        finally:
            log_file.finish()
        return
    if backend != "sim":
        raise BadInput(f"--backend: unknown backend {backend!r} (sim or cflib)")
    from swarmhive.experiments.fly import fly_sim

    record = fly_sim(loaded, method, seed, out, quiet=quiet)
    if not quiet:
        _print_trial(record)


def _print_trial(record: dict) -> None:
    from rich.table import Table

    table = Table(title=f"{record['method']} at {record['platform_speed_mps']} m/s, seed "
                        f"{record['seed']}: {record['outcome']}")
    for column in ("drone", "role", "landed", "landing error (cm)"):
        table.add_column(column)
    for drone in record["drones"]:
        error = drone["landing_error_m"]
        table.add_row(drone["name"], drone["role"], "yes" if drone["landed"] else "no",
                      "-" if error is None else f"{100 * error:.1f}")
    Console().print(table)


def _parse_list(option: str, text: str, cast) -> list:
    parts = [part.strip() for part in text.split(",")]
    if not any(parts):
        raise BadInput(f"{option}: empty list")
    if not all(parts):
        raise BadInput(f"{option}: {text!r} has an empty item (between two commas, or at an "
                       "end)")
    try:
        return [cast(part) for part in parts]
    except ValueError:
        raise BadInput(f"{option}: {text!r} is not a comma-separated list") from None


@app.command()
def campaign(
    out: Annotated[Path | None, typer.Option(help="Folder for results.json, table.md, "
                                                  "figures.")] = None,
    scenario: Annotated[Path | None, typer.Option(help="Scenario YAML; default: the paper's.")]
    = None,
    speeds: Annotated[str, typer.Option(help="Robot speeds in m/s.")] = "0,0.5,1.0,1.5",
    trials: Annotated[int, typer.Option(help="Trials per method and speed.")] = 10,
    methods: Annotated[str, typer.Option(help="Comma-separated methods.")] = "paper",
    seed: Annotated[int, typer.Option(help="Base seed of the campaign.")] = 0,
    workers: Annotated[int, typer.Option(help="Local worker processes (default: all cores).")]
    = 0,
    dask: Annotated[str | None, typer.Option(help="Dask scheduler address, or 'local'.")] = None,
    faults: Annotated[str | None, typer.Option(help="A built-in fault profile.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Finish a campaign folder left "
                                                     "unfinished.")] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar, no table.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
) -> None:
    """Run every (method, speed, trial) with vision in the loop; write the Table I report."""
    from swarmhive.experiments.run_campaign import CampaignRequest, run_campaign_command

    if resume is not None:
        if out is not None and out != resume:
            raise BadInput("--resume: give the campaign folder once, as --resume DIR")
        request = CampaignRequest.from_folder(resume)
    else:
        if out is None:
            raise BadInput("--out: missing (the folder the report is written to)")
        _check_out(out)
        _check_seed(seed)
        loaded = _apply_sets(_load(scenario), set_)
        speed_list = _parse_list("--speeds", speeds, float)
        if any(not 0 <= v <= 10 for v in speed_list):
            raise BadInput("--speeds: each speed must be within 0 to 10 m/s")
        method_list = _parse_list("--methods", methods, str)
        for m in method_list:
            _method(loaded, m)
        if trials < 1:
            raise BadInput(f"--trials: must be at least 1, got {trials}")
        if workers < 0:
            raise BadInput(f"--workers: must be 0 (all cores) or more, got {workers}")
        request = CampaignRequest(loaded, method_list, speed_list, trials, seed, out,
                                  workers, dask, faults)
    run_campaign_command(request, quiet=quiet)


@app.command()
def replay(
    log: Annotated[Path, typer.Argument(help="A flight.mcap written by `swarmhive fly`.")],
    out: Annotated[Path, typer.Option(help="Folder for replay.json.")],
    quiet: Annotated[bool, typer.Option(help="No verdict on stdout.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help="Replay with a changed "
                                                   "scenario field, e.g. --set planner.xi=1.5 "
                                                   "(repeatable).")] = None,
) -> None:
    """Rerun a flight's ground station on its logged observations; compare its commands."""
    from swarmhive.experiments.replay_cli import run_replay
    from swarmhive.logs.log_reader import LogError, read_flight_log

    _check_out(out)
    try:
        flight = read_flight_log(log)
    except LogError as err:
        raise BadInput(str(err)) from None
    scenario = _apply_sets(flight.scenario, set_)
    run_replay(flight, scenario, list(set_ or []), out, quiet=quiet)


@app.command()
def report(
    folders: Annotated[list[Path], typer.Argument(help="Campaign folders (each with a "
                                                      "results.json).")],
    out: Annotated[Path | None, typer.Option(help="Write the tables to this Markdown file "
                                                  "instead of stdout.")] = None,
) -> None:
    """Print the results tables of finished campaigns, with the command that reflies each."""
    from swarmhive.atomic_files import write_text_atomic
    from swarmhive.experiments.report import results_markdown

    try:
        text = results_markdown(folders)
    except ValueError as err:
        raise BadInput(str(err)) from None
    if out is None:
        sys.stdout.write(text)
    else:
        write_text_atomic(out, text)


@app.command("vision-sweep")
def vision_sweep(
    out: Annotated[Path, typer.Option(help="Folder for the sweep table and plot.")],
    quick: Annotated[bool, typer.Option(help="Fewer frames per condition.")] = False,
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """The simulated sensor's datasheet: detection rate and pose error vs distance, angle, blur."""
    _check_seed(seed)
    _check_out(out)
    from swarmhive.experiments.vision_sweep import run_vision_sweep

    rows = run_vision_sweep(out, quick=quick, seed=seed)
    print(f"{len(rows)} conditions written to {out}")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 internal error, 2 bad input)."""
    try:
        result = app(args=argv, standalone_mode=False, prog_name="swarmhive")
    except (BadInput, ScenarioError) as err:
        print(f"swarmhive: error: {err}", file=sys.stderr)
        return 2
    except UsageError as err:
        message = err.format_message().replace("\n", " ")
        if message:  # empty when the usage (no command given) has just been shown
            print(f"swarmhive: error: {message}", file=sys.stderr)
        return 2
    except (typer.Abort, KeyboardInterrupt):
        print("swarmhive: interrupted", file=sys.stderr)
        return 130
    except typer.Exit as err:
        return err.exit_code
    except Exception as err:  # a bug inside: one line, exit code 1
        print(f"swarmhive: internal error: {type(err).__name__}: {err}", file=sys.stderr)
        return 1
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
