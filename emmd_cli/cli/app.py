"""Command line: ``emmd plan``, ``sample``, ``evaluate``, ``compare``, ``render``, ``batch``, ``info``.

Only parsing, one library call and printing live here. Data goes to stdout,
diagnostics to stderr. Exit codes: 0 success; 2 bad input or usage; 3 solved
but infeasible beyond tolerance (output still written); 1 internal error.
Heavy modules are imported inside the commands so ``emmd --help`` stays fast
(the one module of the package allowed to import late).
"""

from __future__ import annotations

import errno
import json
import io
import os
import warnings
import sys
import time
from enum import Enum
from typing import Optional

import typer
from typer._click.exceptions import ClickException, UsageError  # typer vendors its click
from typer.core import TyperGroup

from emmd_cli import __version__, defaults
from emmd_cli.errors import InputError
from emmd_cli.text import strict_json


class _Group(TyperGroup):
    """Usage errors as one ``error: ...`` line and a ``try '... --help'`` hint (exit 2), like every other error."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except UsageError as err:
            if type(err).__name__ == "NoArgsIsHelpError":  # `emmd` alone prints the help
                err.show()
                sys.exit(err.exit_code)
            _err(f"error: {err.format_message()}")
            if err.ctx is not None:
                _err(f"try '{err.ctx.command_path} --help'")
            sys.exit(2)
        except ClickException as err:
            err.show()
            sys.exit(err.exit_code)
        except typer.Abort:
            _err("error: interrupted")
            sys.exit(130)
        sys.exit(rv if isinstance(rv, int) else 0)


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Ergodic coverage trajectories by kernel maximum mean discrepancy (E-MMD).\n\n"
    "INPUT is a mesh (STL, OBJ, PLY, OFF, GLB), a point cloud (PLY without faces), a sample file "
    "(CSV with header x,y[,z][,nx,ny,nz][,w], NPY, NPZ), the name of a bundled mesh (bunny, featuretype, "
    "wind_turbine, submarine, portal_frame, truss_bridge), "
    "or - for CSV samples on stdin.",
)

EXIT_INFEASIBLE = 3
_STARTED = time.perf_counter()  # the CLI's start, for the wall-clock split of `emmd plan -v` and --json
EXTRAS = {"matplotlib": "plot", "mpl_toolkits": "plot", "fast_tsp": "baselines", "robust_laplacian": "baselines"}


RobotName = Enum("RobotName", {name: name for name in defaults.ROBOTS}, type=str)    # choices in --help
DynamicsName = Enum("DynamicsName", {name: name for name in ("kinematic", "double-integrator", "unicycle")}, type=str)
KernelName = Enum("KernelName", {name: name for name in defaults.KERNELS}, type=str)
OutputFormat = Enum("OutputFormat", {"csv": "csv", "npz": "npz"}, type=str)


def _err(msg: str) -> None:
    sys.stderr.write(msg.rstrip("\n") + "\n")


def _inputs(spec: str | None, *paths) -> list:
    """A command's input files for :func:`emmd_cli.io.check_not_input`: ``paths``, the spec and the domain
    file the spec names."""
    from emmd_cli.spec import named_files

    return [*paths, spec, *named_files(spec)]


def _guard(fn, debug: bool = False):
    """Run a command body: InputError or a missing optional extra -> message + exit 2; anything
    unexpected -> exit 1 (``--debug`` or EMMD_DEBUG=1: with its traceback)."""
    debug = debug or bool(os.environ.get("EMMD_DEBUG"))
    from emmd_cli.text import forget_reads

    forget_reads()
    try:
        with warnings.catch_warnings():
            if not debug:  # NumPy's overflow and cast warnings are not messages; --debug shows them
                warnings.simplefilter("ignore")
            return fn()
    except InputError as err:
        if debug:
            import traceback

            traceback.print_exc()
        _err(f"error: {err}")
        raise typer.Exit(err.exit_code)
    except (typer.Exit, typer.Abort):
        raise
    except KeyboardInterrupt:
        _err("error: interrupted")
        raise typer.Exit(130)
    except OSError as err:  # a write that failed after the checks (disk full, folder removed, closed stdout)
        _err(f"error: cannot write {err.filename or 'the output'}: {err.strerror or err}")
        raise typer.Exit(2)
    except ModuleNotFoundError as err:
        root = (err.name or "").split(".")[0]
        if root not in EXTRAS:
            raise
        _err(f"error: this needs the optional package '{root}': pip install 'emmd[{EXTRAS[root]}]'")
        raise typer.Exit(2)
    except Exception as err:  # pragma: no cover - a bug, reported without hiding it
        if debug:
            raise
        _err(f"internal error: {type(err).__name__}: {err} (run with --debug for a traceback)")
        raise typer.Exit(1)


def _version(value: bool) -> None:
    if value:
        print(f"emmd {__version__}")
        raise typer.Exit(0)


@app.callback()
def main_options(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
):
    """Ergodic coverage trajectories by kernel maximum mean discrepancy (E-MMD)."""


def _repair_note(domain, quiet: bool) -> None:
    """What the mesh repair changed, once on stderr."""
    if not quiet and domain.repair is not None and domain.repair.changed:
        _err(f"note: {domain.source}: {domain.repair.summary()}")


def _first_run_note(quiet: bool) -> None:
    """Say once, before the first solve after an install, that the kernels are being compiled."""
    from emmd_cli.kernels.cache_dir import kernels_compiled

    if not quiet and not kernels_compiled():
        _err("compiling the numerical kernels (first run after install; cached for later runs) ...")


def _solver_log(record) -> None:
    worst = f"  worst {record.worst.describe()}" if record.worst is not None else ""
    event = {"stall": "  STALLED", "feasibility": "  after the feasibility phase"}.get(record.event, "")
    _err(f"restart {record.attempt}  outer {record.outer:3d}  it {record.iterations:5d}  objective {record.cost:.6g}  "
         f"violation {record.violation:.3g}  rho {record.rho:.3g}  step {record.step:.3g}{worst}{event}")


def _stall_note(metrics: dict) -> str | None:
    """One line on a solve that stalled: how often, what the feasibility phases did, where it was worst."""
    rows = [r for r in metrics.get("solver_trace", ()) if r["stalls"]]
    if not rows:
        return None
    stalls, phases = sum(r["stalls"] for r in rows), sum(r["feasibility_phases"] for r in rows)
    ended = [r for r in rows if r["stop_reason"] == "stalled"]
    worst = next((r["worst"] for r in reversed(rows) if r["worst"] is not None), None)
    at = "" if worst is None else " (worst at the end: " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else
                                                                       f"{k} {v}" for k, v in worst.items()) + ")"
    return (f"note: the solver stalled {stalls} time{'s' if stalls != 1 else ''} on an infeasible iterate; "
            f"{phases} feasibility phase{'s' if phases != 1 else ''} ran"
            + (f", {len(ended)} start{'s' if len(ended) != 1 else ''} ended stalled" if ended else "") + at)


DEBUG_HELP = "On an error, print the traceback too."


_ORIGIN_HELP = ("The plan's frame as a local tangent plane: x east, y north, z up, metres, origin at LAT,LON "
                "(degrees, WGS84) and ALT metres.")
_CRS_HELP = "The plan's frame is this projected CRS (easting, northing, height; e.g. EPSG:32632, UTM 32N)."


class _Progress:
    """A rich progress bar on stderr for runs over a second; only when stderr is a terminal and not --quiet."""

    DELAY = 1.0

    def __init__(self, enabled: bool, total: int):
        import time

        self.enabled = enabled and sys.stderr.isatty()
        self.bar = None
        self.total = total
        self.t0 = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        import time

        if not self.enabled:
            return
        if self.bar is None:
            if time.monotonic() - self.t0 < self.DELAY:
                return
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("optimizing"), BarColumn(), TextColumn("{task.completed}/{task.total} it"),
                                TimeElapsedColumn(), console=Console(stderr=True), transient=True)
            self.task = self.bar.add_task("plan", total=total)
            self.bar.start()
        self.bar.update(self.task, completed=min(done, total), total=total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


_INPUT_HELP = "Mesh, point cloud, sample file, bundled mesh name, or - (CSV on stdin)."


@app.command()
def plan(
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " Optional when the spec names a domain."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec (see README)."),
    horizon: Optional[int] = typer.Option(None, "--horizon", "-T", min=2, help="Time steps T per agent [default: 100]."),
    samples: Optional[int] = typer.Option(None, "--samples", "-M", min=1, help="Surface/box samples M [default: 2000]."),
    bandwidth: Optional[str] = typer.Option(None, "--bandwidth", help="RBF bandwidth sigma (a length), 'auto' (0.6 x the spacing of N spread samples) or 'moments' (moment-matched: the AMISE-optimal width for N points of the Gaussian with the utility's moments) [default: auto]."),
    robot: RobotName = typer.Option(RobotName("point"), "--robot", help="Robot model: point, drone (free camera poses), multirotor (a double integrator with a yaw-and-pitch gimbal: no camera roll; CSV adds yaw,gimbal_pitch,vx,vy,vz) or panda (arm with a wrist camera)."),
    kernel: KernelName = typer.Option(KernelName("pose"), "--kernel", help="Camera robots' kernel: pose (RBF x von Mises-Fisher on the view, fast) or se3 (SE(3) kernel on rotation matrices; roll about the optical axis free unless --sigma-roll)."),
    sigma_roll: Optional[float] = typer.Option(None, "--sigma-roll", help="With --kernel se3: the log-map SE(3) kernel with this roll bandwidth (radians), so poses rolled about the optical axis differ [default: roll free]."),
    max_turn: Optional[float] = typer.Option(None, "--max-turn", help="Drone: max rotation per step, radians [default: 0.5]."),
    clearance: Optional[float] = typer.Option(None, "--clearance", help="Drone: min distance to the surface [default: stand-off / 2]."),
    flip_normals: bool = typer.Option(False, "--flip-normals", help="Reverse the mesh normals (if the outward guess is wrong)."),
    standoff: Optional[float] = typer.Option(None, "--standoff", help="Push samples along normals by D [default: 10% of the mesh extent; 0 otherwise]."),
    max_step: Optional[float] = typer.Option(None, "--max-step", help="Step bound L: |x[t+1]-x[t]| <= L [default: 2 sigma]."),
    dt: Optional[float] = typer.Option(None, "--dt", help="Seconds per time step: the CSV's t column is k x dt [default: 1; panda 0.1]."),
    dynamics: Optional[DynamicsName] = typer.Option(None, "--dynamics", help="Point robot's motion model: kinematic (a bound on each step), double-integrator (position and velocity, a constant acceleration over each step; CSV adds vx,vy[,vz]) or unicycle (2-D: x, y, heading; constant speed and turn rate over each step, so every step is an arc; CSV adds heading) [default: kinematic]."),
    max_speed: Optional[float] = typer.Option(None, "--max-speed", help="Double integrator, unicycle, multirotor (horizontal): max speed, length per second, at every instant [default: max-step / dt]."),
    max_accel: Optional[float] = typer.Option(None, "--max-accel", help="Double integrator, multirotor: max acceleration |a|, length per second squared [default: max-speed / (2 dt): full speed in two steps]."),
    max_climb_rate: Optional[float] = typer.Option(None, "--max-climb-rate", help="Multirotor: max vertical speed, length per second [default: max-speed / 2]."),
    max_yaw_rate: Optional[float] = typer.Option(None, "--max-yaw-rate", help="Multirotor: max yaw rate, radians per second [default: 0.5 / dt]."),
    max_pitch_rate: Optional[float] = typer.Option(None, "--max-pitch-rate", help="Multirotor: max gimbal pitch rate, radians per second [default: 0.5 / dt]."),
    gimbal_pitch: Optional[str] = typer.Option(None, "--gimbal-pitch", help="Multirotor: gimbal pitch range MIN,MAX in degrees, 0 level, -90 straight down [default: -90,30]."),
    min_separation: Optional[float] = typer.Option(None, "--min-separation", help="Fleets (--agents N) of drones or multirotors: the least distance between two agents at the same time, along every step (both moving linearly over it) [default: the clearance]; of Panda arms: between their links' skeletons along every joint step [default: 0.2 m]."),
    max_flight_time: Optional[float] = typer.Option(None, "--max-flight-time", help="Split the mission into sorties of at most S seconds each, transits from and to --home included (straight, clear, at top speed), with the least total transit time; writes OUT.sortie<k>.csv and the index OUT.sorties.csv beside -o."),
    home: Optional[str] = typer.Option(None, "--home", help="With --max-flight-time: where every sortie starts and ends, X,Y[,Z] in the plan's frame."),
    flown: Optional[str] = typer.Option(None, "--flown", help="Resume: a trajectory already flown (CSV, NPZ, a mission emmd reads back, a PX4 .ulg log resampled every --dt); the plan's T new steps continue from its last state, its states counted in the time average as fixed history (--json mmd2 is of both). The kinematic point robot, a drone (its last pose) or a multirotor (its last pose and velocity)."),
    origin: Optional[str] = typer.Option(None, "--origin", help="With --flown: a geodetic log's frame, " + _ORIGIN_HELP),
    crs: Optional[str] = typer.Option(None, "--crs", help="With --flown: a geodetic log's frame, " + _CRS_HELP),
    max_turn_rate: Optional[float] = typer.Option(None, "--max-turn-rate", help="Unicycle: max turn rate, radians per second [default: a quarter turn per step]."),
    min_turn_radius: Optional[float] = typer.Option(None, "--min-turn-radius", help="Unicycle: least turning radius, a length [default: 0, none]."),
    reverse: Optional[bool] = typer.Option(None, "--reverse/--no-reverse", help="Unicycle: may drive backwards [default: no]."),
    agents: Optional[int] = typer.Option(None, "--agents", min=1, help="Number of robots sharing one time average [default: 1]."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=2**63 - 1, help="Random seed (sampling, initialization) [default: 0]."),
    max_iter: Optional[int] = typer.Option(None, "--max-iter", min=1, help="Cap on conjugate-gradient iterations per restart (the solver stops earlier when converged) [default: 1000; 600 for drone and panda]."),
    restarts: Optional[int] = typer.Option(None, "--restarts", min=1, max=64, help="Initial tours to solve from, each screened for 50 iterations, the best solved to the end [default: 2 up to T x agents x M = 2e7, else 1]; a panda solves its start pose and K-1 sweeps around the object by successive halving (all K, then the better half, ..., one) and keeps the last standing if feasible [default: 4]."),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, max=256, help="Threads screening the restarts side by side [default: 1; more were slower on 2 cores]."),
    compress: bool = typer.Option(True, "--compress/--no-compress", help="Point robots with 50,000 samples or more: plan on one weighted centroid per grid cell (side sigma/4, sigma/8 or sigma/16: the coarsest whose bound on the MMD error is at most 0.01; bound and exact objective change in --json 'compression')."),
    time_limit: Optional[float] = typer.Option(None, "--time-limit", help="Seconds the solve may take; then it stops, restores and reports stop_reason 'time limit' (exit 0 if feasible, else 3) [default: 60 s + 2e-7 s x max-iter x (N^2 + N M), N = agents x horizon, M samples, at most 1800 s]."),
    cache: bool = typer.Option(True, "--cache/--no-cache", help="Take a mesh from the cache of repaired meshes when it is there (keyed by the file's content; planning again on the same mesh skips reading and repairing it)."),
    output: Optional[str] = typer.Option(None, "--output", "-o", help="OUT.csv, OUT.npz or - (CSV on stdout) [default: - unless --json]."),
    fmt: Optional[OutputFormat] = typer.Option(None, "--format", help="csv or npz: the format of -o - (a file's suffix decides otherwise)."),
    json_out: bool = typer.Option(False, "--json", help="Print the metrics as one JSON object on stdout."),
    preview: Optional[str] = typer.Option(None, "--preview", help="Write a picture of domain and path, as emmd render draws it (PNG/PDF/SVG/JPG; .html: an interactive page that works offline; .glb: a 3-D scene)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar or summary on stderr."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Log every outer solver iteration on stderr (iterations, objective, violation, rho, step)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Plan an ergodic coverage trajectory and write it as CSV or NPZ."""
    values = dict(locals())  # the options by parameter name, as emmd batch passes a job's

    def body():
        from emmd_cli.cli.options import plan_request
        from pathlib import Path

        from emmd_cli.drawing import RENDER_SUFFIXES
        from emmd_cli.io import check_not_input, check_output

        out = output if output is not None else (None if json_out else "-")
        if out == "-" and json_out:
            raise InputError("--json and -o - both want stdout; write the trajectory to a file")
        if fmt is not None and out not in (None, "-") and Path(out).suffix.lower() != f".{fmt.value}":
            raise InputError(f"--format {fmt.value} does not match the output {out}: --format is for -o -")
        check_output(out)
        check_output(preview, RENDER_SUFFIXES, "preview")
        check_not_input([out, preview], _inputs(spec, input, flown))
        req = plan_request(values)
        if max_flight_time is not None and out in (None, "-"):
            raise InputError("--max-flight-time writes one file per sortie beside -o: give -o OUT.csv or OUT.npz")
        _plan(req, out, fmt.value if fmt is not None else None, preview, json_out, quiet, verbose)

    _guard(body, debug)


def _plan(req, out: str | None, fmt: str | None, preview: str | None, json_out: bool, quiet: bool,
          verbose: bool) -> None:
    """Build and solve the plan, write the preview, the output and the JSON, and report on stderr."""
    global _quick_exit
    from emmd_cli.io import all_or_nothing, write_plan
    from emmd_cli.planner import build_problem, solve

    t0 = time.perf_counter()
    prob = build_problem(req)
    t_load = time.perf_counter()
    _repair_note(prob.domain, quiet)
    _first_run_note(quiet)
    bar = _Progress(not quiet and not verbose, prob.solver.max_iter)
    try:
        result = solve(prob, bar, _solver_log if verbose else None)
    finally:
        bar.close()
    t_solve = time.perf_counter()
    m = result.metrics
    with all_or_nothing():  # the files are renamed into place only once the JSON is on stdout
        if preview:
            from emmd_cli.drawing.render import render_preview

            render_preview(prob.targets, prob.weights, result.trajectory, preview,
                           f"{prob.domain.source}: T={m['horizon']}, MMD^2={m['mmd2']:.4g}, coverage={m['coverage']:.0%}",
                           mesh=prob.domain.mesh, frustum_size=0.5 * prob.standoff, surface=prob.domain.surface,
                           outlines=None if prob.airspace is None else prob.airspace.outlines())
        if out is not None:
            write_plan(result, out, fmt)
        t_write = time.perf_counter()
        wall = {"startup": t0 - _STARTED, **prob.seconds, "solve": m["solve_seconds"],
                "metrics": t_solve - t_load - m["solve_seconds"],  # JIT loading and scoring too
                "write": t_write - t_solve, "total": t_write - _STARTED}
        if json_out:
            print(strict_json({**m, "version": __version__, "seed": prob.solver.seed, "config": result.config,
                               "wall_seconds": wall}, sort_keys=True))
        sys.stdout.flush()
    if verbose:
        _err("wall seconds: " + ", ".join(f"{k} {v:.3f}" for k, v in wall.items()))
    _quick_exit = True  # the outputs are in place: the process may end without the teardown
    note = _stall_note(m)
    if note is not None and not quiet:
        _err(note)
    if not quiet:
        _err(f"planned {m['agents']}x{m['horizon']} {prob.robot} steps on {prob.domain.source}: "
             f"MMD^2 {m['mmd2']:.4g}, coverage {m['coverage']:.1%}, length {m['length']:.4g}, "
             f"{'feasible' if m['feasible'] else 'INFEASIBLE'}, {m['solve_seconds']:.2f} s")
    if not result.feasible:
        _err(f"error: the plan is infeasible after restoration: {m['verdict']} (amounts relative to the "
             f"bound, tolerance {prob.solver.tol:g}); the constraints may be impossible together: check "
             "start/end/bounds against --max-step, --max-turn, --clearance and --horizon")
        raise typer.Exit(EXIT_INFEASIBLE)


@app.command()
def sample(
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec."),
    samples: Optional[int] = typer.Option(None, "--samples", "-M", min=1, help="Number of samples M [default: 2000]."),
    standoff: Optional[float] = typer.Option(None, "--standoff", help="Push samples along normals by D."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=2**63 - 1, help="Random seed [default: 0]."),
    output: str = typer.Option("-", "--output", "-o", help="SAMPLES.csv, SAMPLES.npz or - (CSV on stdout)."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Sample the domain (with stand-off and utility weights) and write x,y[,z][,nx,ny,nz],w."""

    def body():
        from emmd_cli.io import check_not_input, check_output, write_samples
        from emmd_cli.planner import PlanRequest
        from emmd_cli.sampling import build_samples

        check_output(output)
        check_not_input([output], _inputs(spec, input))
        ss = build_samples(PlanRequest(input=input, spec=spec, samples=samples, standoff=standoff, seed=seed))
        write_samples(ss.targets, ss.domain.normals, ss.weights, output)

    _guard(body, debug)


@app.command()
def evaluate(
    trajectory: str = typer.Argument(..., help="Trajectory CSV or NPZ written by emmd plan (any robot), a mission (.plan, .waypoints with --origin or --crs; a ROS 2 bag directory), or - (CSV on stdin)."),
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " Sampled as emmd plan would."),
    samples_file: Optional[str] = typer.Option(None, "--samples", help="Sample file to score against (CSV/NPY/NPZ)."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec (with INPUT)."),
    count: Optional[int] = typer.Option(None, "--count", help="Samples drawn from INPUT [default: 2000]."),
    standoff: Optional[float] = typer.Option(None, "--standoff", help="Stand-off for INPUT samples."),
    bandwidth: Optional[float] = typer.Option(None, "--bandwidth", help="Bandwidth sigma [default: the NPZ's, else auto]."),
    radius: Optional[float] = typer.Option(None, "--radius", help="Coverage radius R [default: sigma]."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=2**63 - 1, help="Random seed for sampling INPUT [default: 0]."),
    occlusion: bool = typer.Option(True, "--occlusion/--no-occlusion", help="Camera trajectories: the mesh hides what lies behind it (the unoccluded shares are reported too)."),
    origin: Optional[str] = typer.Option(None, "--origin", help="A .plan or .waypoints mission: " + _ORIGIN_HELP),
    crs: Optional[str] = typer.Option(None, "--crs", help="A .plan or .waypoints mission: " + _CRS_HELP),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Score a trajectory: mmd2, emmd, coverage, length, max_step."""

    def body():
        from emmd_cli.cli.options import georef_option
        from emmd_cli.cli.evaluate import evaluate_trajectory

        if samples_file is not None and input is not None:
            raise InputError("give one of INPUT or --samples, not both")
        if samples_file is None and input is None and spec is None:
            raise InputError("give INPUT, --samples, or a --spec that names a domain")
        if trajectory == "-" and "-" in (input, samples_file):
            raise InputError("the trajectory and the samples cannot both come from stdin")
        for name, val in (("bandwidth", bandwidth), ("radius", radius)):
            if val is not None and not (0 < val < float("inf")):
                raise InputError(f"--{name} must be positive, got {val}")
        m = evaluate_trajectory(trajectory, input=input, samples_file=samples_file, spec=spec, count=count,
                                standoff=standoff, bandwidth=bandwidth, radius=radius, seed=seed, occlusion=occlusion,
                                georef=georef_option(origin, crs))
        if json_out:
            print(strict_json(m, sort_keys=True))
        else:
            for k in sorted(m):
                print(f"{k:16s} {m[k]:.6g}" if isinstance(m[k], float) else f"{k:16s} {m[k]}")

    _guard(body, debug)


@app.command()
def compare(
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " Optional when the spec names a domain."),
    methods: Optional[str] = typer.Option(None, "--methods",
                                          help="Comma-separated: emmd, fes, smc, hedac, hedac-camera, tsp, lb-spectral (inapplicable ones are skipped) [default: emmd,fes,smc,hedac,tsp,lb-spectral; with --robot drone: emmd,hedac-camera]."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec."),
    horizon: Optional[int] = typer.Option(None, "--horizon", "-T", min=2, help="Time steps T [default: 100]."),
    samples: Optional[int] = typer.Option(None, "--samples", "-M", min=1, help="Samples M [default: 2000]."),
    bandwidth: Optional[str] = typer.Option(None, "--bandwidth", help="Bandwidth sigma, 'auto' or 'moments' (see emmd plan). Given (not auto), it is every method's one length scale: FES plans with it instead of its own rule."),
    standoff: Optional[float] = typer.Option(None, "--standoff", help="Push samples along normals by D."),
    max_step: Optional[float] = typer.Option(None, "--max-step", help="Step bound L [default: 2 sigma]."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=2**63 - 1, help="Random seed [default: 0]."),
    robot: RobotName = typer.Option(RobotName("point"), "--robot", help="point (every method) or drone (camera methods: emmd, hedac-camera; scored by seen share with occlusion)."),
    json_out: bool = typer.Option(False, "--json", help='Print {"methods": {name: {mmd2, coverage, length, spectral, seconds}}}.'),
    preview: Optional[str] = typer.Option(None, "--preview", help="Write a panel of every method's path (PNG/PDF/SVG)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Run the baselines and E-MMD on the same task and score them with the same metrics."""

    def body():
        from emmd_cli.cli.options import bandwidth_option
        from emmd_cli.cli.compare import compare as run_compare
        from emmd_cli.io import check_not_input, check_output
        from emmd_cli.planner import PlanRequest
        from emmd_cli.drawing.render import PREVIEW_SUFFIXES, render_panels

        check_output(preview, PREVIEW_SUFFIXES, "preview")
        check_not_input([preview], _inputs(spec, input))
        chosen = methods if methods is not None else ("emmd,hedac-camera" if robot.value == "drone" else
                                                      "emmd,fes,smc,hedac,tsp,lb-spectral")
        names = [m.strip() for m in chosen.split(",") if m.strip()]
        if not names:
            raise InputError("--methods needs at least one method")
        req = PlanRequest(input=input, spec=spec, horizon=horizon, samples=samples, bandwidth=bandwidth_option(bandwidth),
                          standoff=standoff, max_step=max_step, seed=seed, robot=robot.value)
        note = (lambda name: _err(f"running {name} ...")) if not quiet else None
        result = run_compare(req, names, note)
        if preview:
            prob = result.problem
            render_panels(prob.targets, prob.weights, result.paths, preview, mesh=prob.domain.mesh)
        print(strict_json(result.as_dict(), sort_keys=True, default=float) if json_out else "\n".join(result.table()))

    _guard(body, debug)


@app.command()
def export(
    plan_file: str = typer.Argument(..., metavar="PLAN", help="A plan NPZ from emmd plan -o PLAN.npz (its zones and sorties come with it), or its CSV."),
    output: str = typer.Option(..., "--output", "-o", help="OUT.plan (QGroundControl), OUT.waypoints (MAVLink QGC WPL 110), OUT.kmz (DJI WPML), OUT.kml (Google Earth), OUT.geojson, OUT.csv with --format litchi, or DIR with --format ros2 (a ROS 2 bag, MCAP)."),
    fmt: Optional[str] = typer.Option(None, "--format", help="plan, waypoints, kmz, kml, geojson, litchi or ros2 [default: from the suffix of -o]."),
    origin: Optional[str] = typer.Option(None, "--origin", help=_ORIGIN_HELP),
    crs: Optional[str] = typer.Option(None, "--crs", help=_CRS_HELP),
    units: str = typer.Option("m", "--units", help="The plan's length unit: m, mm, cm, ft or in (missions are in metres)."),
    altitude_mode: str = typer.Option("relative", "--altitude-mode", help="relative (heights above home, which is on the ground below the planned start, or --home of the sorties) or amsl (the heights of the frame: ALT + z)."),
    split: bool = typer.Option(False, "--split", help="One mission per sortie of a plan made with --max-flight-time: OUT.sortie<k>.<suffix>."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No summary on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Write a plan as a mission an autopilot, a GIS or ROS reads (georeferenced with --origin or --crs)."""

    def body():
        from emmd_cli.cli.options import georef_option
        from emmd_cli.exchange.export import export as export_plan
        from emmd_cli.io import check_not_input

        if output == "-":
            raise InputError("-o -: export writes files, not stdout")
        check_not_input([output], [plan_file])
        written = export_plan(plan_file, output, fmt, georef_option(origin, crs), units, altitude_mode, split)
        if not quiet:
            _err(f"wrote {', '.join(written)}")

    _guard(body, debug)


@app.command()
def replan(
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " Optional when the spec names a domain."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec (see README)."),
    robot: str = typer.Option("point", "--robot", help="point (states x,y[,z]), drone (poses x,y,z,qw,qx,qy,qz), multirotor (x,y,z,qw,qx,qy,qz,yaw,gimbal_pitch,vx,vy,vz) or panda (q1..q7,x,y,z,qw,qx,qy,qz: the joint angles are read, the pose is theirs)."),
    window: int = typer.Option(50, "--window", "-W", min=1, help="States per window."),
    serve_mode: bool = typer.Option(False, "--serve", help="Answer JSON lines on stdin with JSON lines on stdout (see README); EOF ends the loop."),
    simulate_steps: Optional[int] = typer.Option(None, "--simulate", help="Run the loop against the spec's world for T executed steps and write the executed trajectory (-o)."),
    execute: int = typer.Option(10, "--execute", "-K", min=1, help="With --simulate: states executed of each window."),
    samples: Optional[int] = typer.Option(None, "--samples", "-M", min=1, help="Surface/box samples M [default: 2000]."),
    bandwidth: Optional[str] = typer.Option(None, "--bandwidth", help="RBF bandwidth sigma (a length) or 'auto' [default: auto for the window]."),
    max_step: Optional[float] = typer.Option(None, "--max-step", help="Step bound L [default: 2 sigma]."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=2**63 - 1, help="Random seed (sampling, the first window's tour) [default: 0]."),
    iterations: int = typer.Option(40, "--iterations", min=1, help="NCG iterations per window (each warm-started from the last)."),
    output: Optional[str] = typer.Option(None, "--output", "-o", help="With --simulate: the executed trajectory, OUT.csv or OUT.npz."),
    json_out: bool = typer.Option(False, "--json", help="With --simulate: print a JSON summary (windows, mmd2, solve times) on stdout."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Receding-horizon replanning: windows planned again as states are executed (point robot, drone, multirotor, Panda)."""

    def body():
        from emmd_cli.cli.options import bandwidth_option
        from emmd_cli.cli.replan import serve, simulate
        from emmd_cli.io import all_or_nothing, atomic_write, check_not_input, check_output, trajectory_csv
        from emmd_cli.pipelines.replan import Replanner
        from emmd_cli.pipelines.replan_camera import DroneReplanner, MultirotorReplanner
        from emmd_cli.pipelines.replan_panda import PandaReplanner
        from emmd_cli.planner import PlanRequest, build_problem

        loops = {"point": Replanner, "drone": DroneReplanner, "multirotor": MultirotorReplanner,
                 "panda": PandaReplanner}
        if robot not in loops:
            raise InputError(f"--robot {robot}: the replanning loop is built for {', '.join(loops)} so far")

        if serve_mode == (simulate_steps is not None):
            raise InputError("give one of --serve or --simulate T")
        if simulate_steps is not None and output is None:
            raise InputError("--simulate writes the executed trajectory: give -o OUT.csv")
        check_output(output)
        check_not_input([output], _inputs(spec, input))
        req = PlanRequest(input=input, spec=spec, robot=robot, horizon=window + 1, samples=samples,
                          bandwidth=bandwidth_option(bandwidth), max_step=max_step, seed=seed, compress=False)
        planner = loops[robot](build_problem(req), window, iterations)
        if serve_mode:
            serve(planner)
            return
        traj, reports = simulate(planner, simulate_steps, execute)
        text = trajectory_csv(traj)
        with all_or_nothing():  # the trajectory lands only when the summary reached stdout too
            atomic_write(output, lambda fh: fh.write(text.encode()))
            if json_out:
                times = sorted(r["solve_ms"] for r in reports)
                sys.stdout.write(json.dumps({"windows": len(reports), "steps": simulate_steps, "mmd2": reports[-1]["mmd2"],
                                             "all_feasible": all(r["feasible"] for r in reports),
                                             "median_solve_ms": times[len(times) // 2],
                                             "revealed": [{"term": j, "step": k} for j, k in planner.revealed]}) + "\n")
                sys.stdout.flush()

    _guard(body, debug)


@app.command()
def render(
    trajectory: str = typer.Argument(..., help="Trajectory CSV or NPZ written by emmd plan (any robot), a mission (.plan, .waypoints with --origin or --crs; a ROS 2 bag directory), or - (CSV on stdin)."),
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " The domain the plan was made on [default for an NPZ: its stored samples and weights, on the mesh of its stored input when that is a bundled mesh or an existing file]."),
    output: str = typer.Option(..., "--output", "-o", help="OUT.png (or .pdf, .svg, .jpg): two shaded views; OUT.html: an interactive page that works offline; OUT.glb: a 3-D scene."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML spec of the plan: its domain and utility (and a Panda's robot.object_pose, which places the object)."),
    title: Optional[str] = typer.Option(None, "--title", help="Title [default: input, robot, steps, and an NPZ's MMD^2 and coverage]."),
    origin: Optional[str] = typer.Option(None, "--origin", help="A .plan or .waypoints mission: " + _ORIGIN_HELP),
    crs: Optional[str] = typer.Option(None, "--crs", help="A .plan or .waypoints mission: " + _CRS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No notes or summary on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Draw a plan: the mesh shaded and coloured by utility, the path coloured by time, camera frusta.

    The extension of -o picks the format: PNG/PDF/SVG/JPG (needs matplotlib), HTML or GLB.
    """

    def body():
        from emmd_cli.cli.options import georef_option
        from emmd_cli.io import check_not_input, check_output
        from emmd_cli.drawing.render import RENDER_SUFFIXES, render_file
        from emmd_cli.drawing.scene import load_scene

        if output == "-":
            raise InputError("-o -: render writes a file (.png, .html, .glb, ...), not stdout")
        check_output(output, RENDER_SUFFIXES, "output")
        check_not_input([output], _inputs(spec, trajectory, input))
        scene = load_scene(trajectory, input, spec, title, georef_option(origin, crs))
        if not quiet:
            for note in scene.notes:
                _err(note)
        render_file(scene, output)
        if not quiet:
            what = f"mesh of {len(scene.mesh[1])} faces" if scene.mesh is not None else f"{len(scene.samples)} samples"
            _err(f"wrote {output}: {scene.kind} path {scene.agents}x{scene.horizon} on {what}")

    _guard(body, debug)


@app.command()
def info(
    input: Optional[str] = typer.Argument(None, help=_INPUT_HELP + " Optional when the spec names a domain."),
    spec: Optional[str] = typer.Option(None, "--spec", help="YAML utility spec."),
    robot: RobotName = typer.Option(RobotName("point"), "--robot", help="The robot whose defaults to show."),
    horizon: Optional[int] = typer.Option(None, "--horizon", "-T", min=2, help="Horizon the defaults are for [default: 100]."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Summarize an input: kind, extents, bodies, watertight, faces or points, and the defaults plan would pick."""

    def body():
        from emmd_cli.cli.info import describe

        d = describe(input, spec=spec, robot=robot.value, horizon=horizon)
        if json_out:
            print(strict_json(d, sort_keys=True))
            return
        for key, value in d.items():
            if isinstance(value, dict):
                print(f"{key}:")
                for k, v in value.items():
                    print(f"  {k:18s} {_fmt(v)}")
            else:
                print(f"{key:20s} {_fmt(value)}")

    _guard(body, debug)


@app.command()
def batch(
    jobs_file: str = typer.Argument(..., metavar="JOBS.yaml", help="Jobs: 'jobs:' (input + emmd plan's long option names), optional 'defaults:' and 'sweep:' (option: [values], a Cartesian product)."),
    out_dir: str = typer.Option(..., "--out-dir", "-d", help="Folder for one NAME.npz (+ NAME.job.json) per job, summary.csv and summary.json."),
    workers: int = typer.Option(1, "--workers", "-j", min=1, max=256, help="Local worker processes, each with cores/N kernel threads [default: 1, in this process]."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Send the jobs to a running Dask scheduler, tcp://HOST:PORT (needs emmd[dask]); inputs travel as bytes."),
    resume: bool = typer.Option(False, "--resume", help="Skip jobs whose NPZ and record already exist with the same options."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar or summary line on stderr."),
    debug: bool = typer.Option(False, "--debug", help=DEBUG_HELP),
):
    """Run many plans from JOBS.yaml on local processes or a Dask cluster; exit 1 if any job failed."""
    def body():
        from pathlib import Path

        from emmd_cli.cli import batch as runner
        from emmd_cli.cli.jobs import load_jobs
        from emmd_cli.text import read_text

        plan_cmd = typer.main.get_command(app).commands["plan"]
        jobs = load_jobs(read_text(jobs_file), plan_cmd, Path(jobs_file).resolve().parent
                         if jobs_file != "-" else Path.cwd())
        folder = Path(out_dir)
        bar = _JobBar(not quiet, len(jobs))
        try:
            rows = runner.run_batch(jobs, folder, workers, scheduler, resume, bar.advance)
        finally:
            bar.close()
        counts = runner.counts(rows)
        if not quiet:
            _err(f"{len(jobs)} jobs: " + ", ".join(f"{n} {s}" for s, n in counts.items() if n)
                 + f"; summary in {folder / 'summary.csv'}")
        for _, o in rows:
            if o.status in ("failed", "infeasible") and not quiet:
                _err(f"error: job {o.job} {o.status}: {o.error}")
        if counts["failed"] or counts["infeasible"]:
            raise typer.Exit(1)

    _guard(body, debug)


class _JobBar:
    """A progress bar counting finished jobs, on stderr when it is a terminal."""

    def __init__(self, enabled: bool, total: int):
        self.bar = None
        if enabled and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("jobs"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                console=Console(stderr=True), transient=True)
            self.task = self.bar.add_task("batch", total=total)
            self.bar.start()

    def advance(self, outcome) -> None:  # a job finished or was found done (--resume)
        if self.bar is not None:
            self.bar.advance(self.task)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


class _Closed(io.RawIOBase):
    """Stands in for a standard stream the caller closed (``>&-``, ``<&-``): using it is an OSError,
    which the command reports as a clear message and exit 2."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name

    def _fail(self, *args):
        raise OSError(errno.EBADF, f"standard {self.name} is closed")

    write = read = readline = readinto = _fail

    def flush(self) -> None:  # nothing was written: nothing to flush at exit
        pass

    @property
    def buffer(self):
        return self

    def isatty(self) -> bool:
        return False


_quick_exit = False  # set by a command whose process may end without Python's teardown (see main)


def main() -> None:
    """Run the app. After ``emmd plan`` (its outputs written and closed) the process ends at once once
    stdout and stderr are flushed: the interpreter's teardown (Numba's and its threads') took about half a
    second and does nothing a finished plan needs. A flush that fails takes the ordinary exit."""
    import signal

    if hasattr(signal, "SIGPIPE"):  # `emmd ... | head` ends quietly, like any Unix filter
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    sys.stdin = sys.stdin if sys.stdin is not None else _Closed("input")
    sys.stdout = sys.stdout if sys.stdout is not None else _Closed("output")
    try:
        app()
    except SystemExit as done:
        if not _quick_exit or not isinstance(done.code, (int, type(None))):
            raise
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):
            raise done from None
        os._exit(done.code or 0)


if __name__ == "__main__":
    main()
