"""The `swarmhive` command line: fly, campaign, replay, report, scenario, vision-sweep,
camera-node, camera calibrate, sitl.

Exit codes (docs/outputs.md): 0 for a run that completed, whatever the landing outcome;
2 for bad input, with one line naming what is wrong and nothing written; 1 for an internal
error, with one line naming it and the file its traceback went to; 130 for Ctrl-C, with one
line saying what was kept. Options are checked before any output folder is created.
"""

from __future__ import annotations

import os
import sys
import tempfile
import traceback
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from swarmhive.config import Scenario, ScenarioError, default_scenario_text, load_scenario
from swarmhive.experiments.campaign import CampaignInputError
from swarmhive.experiments.journal import JournalError
from swarmhive.experiments.report_folder import (
    Interrupted,
    ReportFolderError,
    check_out_folder,
    write_error_log,
)

MAX_WORKERS = 256  # local worker processes of one campaign
# Trials per (method, speed), and speeds per campaign: a trial's seed is base * 10^6 +
# speed index * 1000 + trial index (experiments.campaign.trial_seed), distinct up to 1000 each.
MAX_TRIALS = 1000

app = typer.Typer(no_args_is_help=True,
                  help="SwarmHive: a drone swarm landing in formation on a moving robot.")
scenario_app = typer.Typer(no_args_is_help=True, help="Show or check scenario files.")
app.add_typer(scenario_app, name="scenario")
camera_app = typer.Typer(no_args_is_help=True, help="Calibrate the leader's camera.")
app.add_typer(camera_app, name="camera")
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


class BackendName(StrEnum):
    sim = "sim"
    cflib = "cflib"


def _complete_method(incomplete: str) -> list[str]:
    from swarmhive.config.ground_station import default_methods

    return [name for name in default_methods() if name.startswith(incomplete)]


class BadInput(Exception):
    """Bad input at the edge: printed as one line, exit code 2."""


class _Run:
    """What `main` reports beside an error: the folder an internal error's traceback goes to
    (the command's output folder, once its options are checked), whether Ctrl-C was told."""

    error_log_folder: Path | None = None
    interrupt_told = False


def _output_folder(out: Path) -> None:
    _Run.error_log_folder = out


def _interrupted(err: Interrupted) -> typer.Exit:
    """Say what an interrupted command kept, in one line; the exit for Ctrl-C."""
    print(f"swarmhive: {err}", file=sys.stderr)
    _Run.interrupt_told = True
    return typer.Exit(130)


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
FORCE_HELP = "Replace the older report --out holds (its files are removed first)."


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
    method: Annotated[str, typer.Option(help="paper, predictive, or one the scenario defines.",
                                        autocompletion=_complete_method)] = "paper",
    seed: Annotated[int, typer.Option(help="Trial seed: same seed, same trial.")] = 0,
    quiet: Annotated[bool, typer.Option(help="No progress bar, no table.")] = False,
    backend: Annotated[BackendName, typer.Option(help="sim, or cflib for real Crazyflies.")]
    = BackendName.sim,
    crazyflies: Annotated[Path | None, typer.Option(help="cflib: the swarm file.")] = None,
    mocap: Annotated[str | None, typer.Option(help="cflib: TYPE:HOST of motion capture, or zmq:tcp://HOST:PORT.")]
    = None,
    camera: Annotated[str | None, typer.Option(help="cflib: ZeroMQ address of the leader's "
                                                    "camera node.")] = None,
    dry_run: Annotated[bool, typer.Option(help="cflib: connect and check, never arm.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
    live: Annotated[bool, typer.Option(help="Serve the flight to Foxglove while it flies.")]
    = False,
    live_rate: Annotated[float, typer.Option(help="--live, sim: simulated seconds per "
                                                  "second.")] = 1.0,
    live_port: Annotated[int, typer.Option(help="--live: WebSocket port.")] = 8765,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
) -> None:
    """Fly one trial with vision in the loop and report each drone's landing."""
    _check_seed(seed)
    loaded = _speed_override(_apply_sets(_load(scenario), set_), speed)
    _method(loaded, method)
    live_options = _live_options(live, live_rate, live_port)
    _check_out(out)
    check_out_folder(out, force)
    _output_folder(out)
    if backend == BackendName.cflib:
        from swarmhive.logs.python_logging import log_to_file

        log_to_file(out)
        from swarmhive.hardware.cli import fly_hardware
        from swarmhive.logs.recorder import FlightLogFile

        # The flight log of a real flight: what `swarmhive replay` reruns.
        log_file = FlightLogFile(out, loaded, method, live=live_options)
        try:
            fly_hardware(loaded, method, out, crazyflies, mocap, camera, dry_run, quiet,
                         tick_sink=log_file, hardware_sink=log_file.log_hardware)
        finally:
            log_file.finish()
        return
    from swarmhive.experiments.fly import fly_sim

    try:
        record = fly_sim(loaded, method, seed, out, quiet=quiet, live=live_options)
    except Interrupted as err:
        raise _interrupted(err) from None
    if not quiet:
        _print_trial(record)


def _live_options(live: bool, rate: float, port: int):
    if not live:
        return None
    from swarmhive.logs.live import LiveOptions

    try:
        return LiveOptions(port=port, rate=rate)
    except ValueError as err:
        raise BadInput(str(err)) from None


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


DEFAULT_SPEEDS = "0,0.5,1.0,1.5"
DEFAULT_TRIALS = 10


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
    speeds: Annotated[str | None, typer.Option(
        help=rf"Robot speeds in m/s \[default: {DEFAULT_SPEEDS}].")] = None,
    trials: Annotated[int | None, typer.Option(
        help=rf"Trials per method and speed \[default: {DEFAULT_TRIALS}].")] = None,
    methods: Annotated[str | None, typer.Option(
        help=r"Comma-separated methods \[default: paper].")] = None,
    seed: Annotated[int | None, typer.Option(
        help=r"Base seed of the campaign \[default: 0].")] = None,
    workers: Annotated[int, typer.Option(help="Local worker processes (default: all cores).")]
    = 0,
    dask: Annotated[str | None, typer.Option(help="Dask scheduler address, or 'local'.")] = None,
    faults: Annotated[str | None, typer.Option(help="A built-in fault profile.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Finish a campaign folder left "
                                                     "unfinished (options given beside it must "
                                                     "match its campaign.json; in the lab, "
                                                     "--mocap, --camera and --pause-s replace "
                                                     "the saved ones).")] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar, no table.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
    backend: Annotated[BackendName, typer.Option(help="sim, or cflib: fly the trials in the "
                                                      "lab.")] = BackendName.sim,
    crazyflies: Annotated[Path | None, typer.Option(help="cflib: the swarm file, with the "
                                                         "robot's platform: body.")] = None,
    mocap: Annotated[str | None, typer.Option(help="cflib: TYPE:HOST of motion capture, or "
                                                   "zmq:tcp://HOST:PORT.")] = None,
    camera: Annotated[str | None, typer.Option(help="cflib: ZeroMQ address of the leader's "
                                                    "camera node.")] = None,
    pause_s: Annotated[float | None, typer.Option(help="cflib: wait this long before each "
                                                       "trial instead of Enter (no pause "
                                                       "without a terminal).")] = None,
) -> None:
    """Run every (method, speed, trial) with vision in the loop; write the Table I report."""
    from swarmhive.experiments.run_campaign import CampaignRequest, run_campaign_command

    _check_campaign_backend(backend, crazyflies, mocap, camera, pause_s, workers, dask, faults,
                            resume)
    if seed is not None:
        _check_seed(seed)
    loaded = (_apply_sets(_load(scenario), set_)
              if resume is None or scenario is not None or set_ else None)
    speed_list = _parse_list("--speeds", speeds, float) if speeds is not None else None
    if speed_list is not None and any(not 0 <= v <= 10 for v in speed_list):
        raise BadInput("--speeds: each speed must be within 0 to 10 m/s")
    method_list = _parse_list("--methods", methods, str) if methods is not None else None
    if trials is not None and not 1 <= trials <= MAX_TRIALS:
        raise BadInput(f"--trials: must be from 1 to {MAX_TRIALS}, got {trials} (more would "
                       "reuse seeds; run another campaign with another --seed)")
    if speed_list is not None and len(speed_list) > MAX_TRIALS:
        raise BadInput(f"--speeds: at most {MAX_TRIALS} speeds, got {len(speed_list)}")
    if not 0 <= workers <= MAX_WORKERS:
        raise BadInput(f"--workers: must be from 0 (all cores) to {MAX_WORKERS}, got {workers}"
                       " (more processes than that on one machine is a typo; use --dask)")
    if resume is not None:
        if out is not None and out != resume:
            raise BadInput("--resume: give the campaign folder once, as --resume DIR")
        if force:
            raise BadInput("--force: a resume keeps what its folder holds; drop --force")
        if backend == BackendName.cflib:
            _resume_lab_campaign(resume, {"--scenario": loaded, "--speeds": speed_list,
                                          "--methods": method_list, "--trials": trials,
                                          "--seed": seed}, crazyflies, mocap, camera, pause_s,
                                 quiet)
            return
        request = CampaignRequest.from_folder(resume)
        request.check_matches({"--scenario": loaded, "--speeds": speed_list,
                               "--methods": method_list, "--trials": trials, "--seed": seed,
                               "--faults": faults})
    else:
        if out is None:
            raise BadInput("--out: missing (the folder the report is written to)")
        _check_out(out)
        assert loaded is not None
        method_list = method_list or ["paper"]
        for m in method_list:
            _method(loaded, m)
        speed_list = speed_list or _parse_list("--speeds", DEFAULT_SPEEDS, float)
        if backend == BackendName.cflib:
            assert crazyflies is not None and mocap is not None  # _check_campaign_backend
            _lab_campaign(loaded, method_list, speed_list, trials or DEFAULT_TRIALS, seed or 0,
                          out, crazyflies, mocap, camera, pause_s, force, quiet)
            return
        request = CampaignRequest(loaded, method_list, speed_list, trials or DEFAULT_TRIALS,
                                  seed or 0, out, workers, dask, faults, force=force)
    _output_folder(request.out)
    try:
        run_campaign_command(request, quiet=quiet)
    except Interrupted as err:
        raise _interrupted(err) from None


def _check_campaign_backend(backend: BackendName, crazyflies: Path | None, mocap: str | None,
                            camera: str | None, pause_s: float | None, workers: int,
                            dask: str | None, faults: str | None, resume: Path | None) -> None:
    """The options each backend takes: the lab's only with cflib, none of the simulator's
    parallel or simulated-fault options with it."""
    if backend == BackendName.sim:
        given = [name for name, value in (("--crazyflies", crazyflies), ("--mocap", mocap),
                                          ("--camera", camera), ("--pause-s", pause_s))
                 if value is not None]
        if given:
            raise BadInput(f"{given[0]}: only with --backend cflib (a lab campaign)")
        return
    for name, value in (("--dask", dask), ("--workers", workers or None),
                        ("--faults", faults)):
        if value is not None:
            raise BadInput(f"{name}: not with --backend cflib (the lab flies one trial at a "
                           "time on one swarm, with its own faults)")
    if crazyflies is None and resume is None:
        raise BadInput("--crazyflies: --backend cflib needs the swarm file")
    if mocap is None and resume is None:
        raise BadInput("--mocap: --backend cflib needs TYPE:HOST motion capture")
    if pause_s is not None and not 0 <= pause_s <= 3600:
        raise BadInput(f"--pause-s: must be from 0 to 3600 s, got {pause_s}")


def _lab_campaign(scenario: Scenario, methods: list[str], speeds: list[float], trials: int,
                  seed: int, out: Path, crazyflies: Path, mocap: str, camera: str | None,
                  pause_s: float | None, force: bool, quiet: bool) -> None:
    from swarmhive.experiments.lab_campaign import LabCampaignRequest, run_lab_campaign

    request = LabCampaignRequest(scenario, methods, speeds, trials, seed, out, crazyflies,
                                 mocap, camera, pause_s, force)
    _output_folder(out)
    try:
        run_lab_campaign(request, quiet=quiet)
    except Interrupted as err:
        raise _interrupted(err) from None


def _resume_lab_campaign(folder: Path, given: dict, crazyflies: Path | None, mocap: str | None,
                         camera: str | None, pause_s: float | None, quiet: bool) -> None:
    from swarmhive.experiments.lab_campaign import LabCampaignRequest, run_lab_campaign
    from swarmhive.experiments.run_campaign import CampaignRequest

    request = LabCampaignRequest.from_folder(folder, crazyflies, mocap, camera, pause_s)
    # The request fields given beside --resume must match, as for a simulated campaign.
    CampaignRequest(request.scenario, request.methods, request.speeds, request.trials,
                    request.seed, folder).check_matches(given)
    _output_folder(folder)
    try:
        run_lab_campaign(request, quiet=quiet)
    except Interrupted as err:
        raise _interrupted(err) from None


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
    _output_folder(out)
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
    pool: Annotated[bool, typer.Option("--pool", help="One table over the trials of every "
                                       "folder (one scenario, e.g. several base seeds).")]
    = False,
) -> None:
    """Print the results tables of finished campaigns, with the command that reflies each."""
    from swarmhive.atomic_files import write_text_atomic
    from swarmhive.experiments.report import pooled_markdown, results_markdown

    if out is not None and not out.parent.is_dir():
        raise BadInput(f"--out: the folder {out.parent} does not exist")
    if out is not None and out.is_dir():
        raise BadInput(f"--out: {out} is a folder; give a file name")
    try:
        text = pooled_markdown(folders) if pool else results_markdown(folders)
    except ValueError as err:
        raise BadInput(str(err)) from None
    if out is None:
        sys.stdout.write(text)
        return
    try:
        write_text_atomic(out, text)
    except OSError as err:
        raise BadInput(f"--out: cannot write {out}: {err.strerror}") from None


@app.command("vision-sweep")
def vision_sweep(
    out: Annotated[Path, typer.Option(help="Folder for the sweep table and plot.")],
    quick: Annotated[bool, typer.Option(help="Fewer frames per condition.")] = False,
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """The simulated sensor's datasheet: detection rate and pose error vs distance, angle, blur."""
    _check_seed(seed)
    _check_out(out)
    _output_folder(out)
    from swarmhive.experiments.vision_sweep import run_vision_sweep

    rows = run_vision_sweep(out, quick=quick, seed=seed)
    print(f"{len(rows)} conditions written to {out}")


@app.command("camera-node")
def camera_node(
    source: Annotated[str, typer.Option(help="picamera2, an OpenCV device index (0), or a "
                                             "video file to replay.")] = "picamera2",
    address: Annotated[str, typer.Option(help="ZeroMQ PUB bind address.")] = "tcp://*:5556",
    scenario: Annotated[Path | None, typer.Option(help="Scenario YAML (camera, tag, "
                                                       "vision).")] = None,
    realtime: Annotated[bool, typer.Option(help="Replay a video file at its frame rate "
                                                "(--no-realtime: as fast as processed).")]
    = True,
    calibration: Annotated[Path | None, typer.Option(
        help="A camera file from `swarmhive camera calibrate` (the scenario's "
             "camera.calibration).")] = None,
    frame_every: Annotated[int, typer.Option(
        help="Also send every n-th frame as JPEG, for the ground station's flight log "
             "(at most 10 a second; 0: none).")] = 3,
) -> None:
    """The leader's camera node (on its Pi): frames -> AprilTag + optical flow -> ZeroMQ."""
    from swarmhive.hardware.camera_node import CameraError, run_node

    if not 0 <= frame_every <= 1000:
        raise BadInput(f"--frame-every: must be from 0 (no images) to 1000, got {frame_every}")
    loaded = _load(scenario)
    if calibration is not None:
        try:
            loaded = loaded.with_overrides(**{"camera.calibration": str(calibration)})
        except ScenarioError as err:
            raise BadInput(f"--calibration: {err}") from None
    try:
        node = run_node(loaded, source, address, realtime, frame_every)
    except CameraError as err:
        raise BadInput(str(err)) from None
    print(f"camera-node: {node.frames_processed} frames, {node.detections_sent} detections, "
          f"{node.images_sent} images")


@camera_app.command("calibrate")
def camera_calibrate(
    out: Annotated[Path | None, typer.Option(help="The camera file to write (YAML).")] = None,
    images: Annotated[Path | None, typer.Option(help="A folder of board views (PNG, JPEG, "
                                                     "...), one camera mode.")] = None,
    device: Annotated[str | None, typer.Option(help="A live camera: an OpenCV device index "
                                                    "(0), or a recorded video file.")] = None,
    frames: Annotated[int, typer.Option(help="--device: board views to collect.")] = 20,
    min_views: Annotated[int, typer.Option(help="Refuse to fit fewer usable views.")] = 8,
    squares_x: Annotated[int, typer.Option(help="Board squares across.")] = 11,
    squares_y: Annotated[int, typer.Option(help="Board squares down.")] = 8,
    square_mm: Annotated[float, typer.Option(help="A square's edge as printed (mm).")] = 25.0,
    marker_mm: Annotated[float, typer.Option(help="A marker's edge as printed (mm).")] = 18.0,
    dictionary: Annotated[str, typer.Option(help="The ArUco dictionary (cv2.aruco).")]
    = "DICT_5X5_100",
    board_png: Annotated[Path | None, typer.Option(help="Also write the board to print "
                                                        "(alone: only that).")] = None,
    dpi: Annotated[int, typer.Option(help="--board-png: printer dots per inch.")] = 300,
) -> None:
    """Fit the camera's matrix and distortion to ChArUco board views; write a camera file."""
    from swarmhive.hardware.camera_calibration import run_calibration
    from swarmhive.vision.calibration import CalibrationError

    board = _board_spec(squares_x, squares_y, square_mm, marker_mm, dictionary)
    if min_views < 3:
        raise BadInput(f"--min-views: must be at least 3 (a fit of fx, fy, cx, cy and the "
                       f"distortion), got {min_views}")
    if device is not None and frames < min_views:
        raise BadInput(f"--frames: {frames} is fewer than --min-views {min_views}")
    if not 50 <= dpi <= 2400:
        raise BadInput(f"--dpi: must be from 50 to 2400, got {dpi}")
    try:
        run_calibration(board, out, images, device, frames, min_views, board_png, dpi)
    except CalibrationError as err:
        raise BadInput(str(err)) from None


def _board_spec(squares_x: int, squares_y: int, square_mm: float, marker_mm: float,
                dictionary: str):
    from swarmhive.config import BoardSpec

    for option, value in (("--squares-x", squares_x), ("--squares-y", squares_y)):
        if not 3 <= value <= 100:
            raise BadInput(f"{option}: must be from 3 to 100, got {value}")
    for option, length in (("--square-mm", square_mm), ("--marker-mm", marker_mm)):
        if not 0 < length < 10_000:
            raise BadInput(f"{option}: must be a length in mm above 0, got {length:g}")
    if marker_mm >= square_mm:
        raise BadInput(f"--marker-mm: {marker_mm:g} mm must be smaller than --square-mm "
                       f"({square_mm:g} mm)")
    from swarmhive.vision.calibration import CalibrationError, charuco_board

    board = BoardSpec(squares_x=squares_x, squares_y=squares_y, square_m=square_mm / 1000,
                      marker_m=marker_mm / 1000, dictionary=dictionary)
    try:
        charuco_board(board)
    except CalibrationError as err:
        raise BadInput(f"--dictionary: {err}") from None
    return board


@app.command()
def sitl(
    scenario: Annotated[str | None, typer.Option(
        help="A shipped scenario (e.g. circle) or a file; default: the paper's.")] = None,
    crazyflies: Annotated[Path | None, typer.Option(
        help="Write the swarm file (crazyflies.yaml) naming the served drones here.")] = None,
    camera: Annotated[bool, typer.Option(
        help="Also run the leader's camera node (detections on ZeroMQ).")] = False,
    base_port: Annotated[int, typer.Option(help="UDP port of the first drone, then one "
                                                "port per drone.")] = 19850,
    host: Annotated[str, typer.Option(help="IPv4 address to serve on.")] = "127.0.0.1",
    seed: Annotated[int, typer.Option(help="Seed of the world and the start positions.")] = 0,
    mocap_bridge: Annotated[bool, typer.Option(
        help="Stream each drone's motion capture to its estimator, as a lab's mocap bridge "
             "does (off: the client sends extpos itself).")] = True,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
) -> None:
    """Serve the scenario's drones as Crazyflies on udp:// for cflib tools, until Ctrl-C."""
    _check_seed(seed)
    loaded = _apply_sets(_load(scenario), set_)
    from swarmhive.sitl.serve import SitlInputError, serve

    try:
        serve(loaded, seed, crazyflies, camera, base_port, host, mocap_bridge)
    except SitlInputError as err:
        raise BadInput(str(err)) from None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 internal error, 2 bad input, 130 Ctrl-C)."""
    from swarmhive.logs.python_logging import configure_logging

    configure_logging()
    _Run.error_log_folder, _Run.interrupt_told = None, False
    try:
        result = app(args=argv, standalone_mode=False, prog_name="swarmhive")
    except (BadInput, ScenarioError, ReportFolderError, JournalError,
            CampaignInputError) as err:
        print(f"swarmhive: error: {_one_line(str(err))}", file=sys.stderr)
        return 2
    except typer.TyperException as err:  # the command line's own errors: usage, types
        message = _one_line(err.format_message())
        if message:  # empty when the usage (no command given) has just been shown
            print(f"swarmhive: error: {message}", file=sys.stderr)
        return err.exit_code
    except typer.Exit as err:
        return err.exit_code
    except (typer.Abort, KeyboardInterrupt) as err:
        print(f"swarmhive: {err if isinstance(err, Interrupted) else 'interrupted'}",
              file=sys.stderr)
        return 130
    except Exception as err:  # a bug inside: one line, the traceback in a file, exit code 1
        print(_internal_error(err), file=sys.stderr)
        return 1
    if result == 130 and not _Run.interrupt_told:  # Ctrl-C that no command reported
        print("swarmhive: interrupted", file=sys.stderr)
    return result if isinstance(result, int) else 0


def _one_line(text: str, limit: int = 300) -> str:
    line = " ".join(text.split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _internal_error(err: Exception) -> str:
    """The one line of an internal error; its traceback goes to the output folder's
    swarmhive-error.log (or a temporary file when there is no output folder yet)."""
    text = "".join(traceback.format_exception(err))
    path = write_error_log(_Run.error_log_folder, text)
    where = f"traceback in {path}" if path is not None else "traceback could not be saved"
    detail = _one_line(f"{type(err).__name__}: {err}", limit=200)
    return f"swarmhive: internal error: {detail} ({where}; please report it)"


if __name__ == "__main__":
    sys.exit(main())
