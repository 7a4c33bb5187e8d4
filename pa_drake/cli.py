"""Command-line entry point: ``pa-drake``."""

import argparse
import os
import sys


def _cmd_params(args: argparse.Namespace) -> int:
    """Exit 0: the table printed; 2: the filter matches no system and no parameter."""
    from pa_drake import params as p

    rows = p.select_rows(args.filter)
    if not rows:
        systems = ", ".join(p.parameter_systems())
        print(
            f"pa-drake params: {args.filter!r} matches no system and no parameter name; "
            f"systems: {systems}",
            file=sys.stderr,
        )
        return 2
    try:
        print(p.markdown_table(rows) if args.markdown else p.text_table(rows))
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. `pa-drake params | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def _cmd_run(args) -> int:
    """Exit 0: the run completed within the safety limits (and, with --check, met every floor);
    1: the run failed (safety stop, results not writable, a floor missed with --check);
    2: bad input (scenario, options, output folder), nothing simulated; 130: interrupted."""
    import dataclasses

    from pa_drake.feasibility import check_feasible
    from pa_drake.run import OutputError, prepare_output, print_summary, run_scenario
    from pa_drake.safety import describe_event
    from pa_drake.scenario import (
        ScenarioError,
        load_scenario_text,
        read_scenario_text,
        validate_scenario,
    )
    from pa_drake.sweep.spec import scenario_with_settings

    try:
        text = read_scenario_text(args.scenario)
        scenario = load_scenario_text(text, args.scenario)
        settings = settings_from_args(args)
        if settings:
            scenario, text = scenario_with_settings(
                scenario, settings, f"{args.scenario} (--profile/--set)"
            )
        if args.duration is not None:
            # A shorter run keeps the segments that start within it.
            kept = [g for g in scenario.segments if g.start < args.duration] or scenario.segments
            scenario = dataclasses.replace(scenario, duration=args.duration, segments=kept)
            validate_scenario(scenario, f"{args.scenario} (--duration)")
        check_feasible(scenario, args.scenario)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.meshcat or args.replay:
        from pa_drake.viz import MeshcatHostError, resolve_host

        try:
            resolve_host(args.host)
        except MeshcatHostError as e:
            print(f"error: --host {args.host!r}: {e}", file=sys.stderr)
            return 2
    try:
        prepare_output(args.out, force=args.force)
    except OutputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    meshcat = None
    if args.meshcat or args.replay:
        meshcat = _start_meshcat(args)
        if meshcat is None:
            return 2
        if args.meshcat:
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
    try:
        result = run_scenario(
            scenario,
            args.out,
            progress=not args.quiet,
            meshcat=meshcat,
            force=args.force,
            scenario_text=text,
            source=str(args.scenario),
            command=["pa-drake", *sys.argv[1:]],
        )
    except OutputError as e:
        print(f"error: {e}; the run's results are lost", file=sys.stderr)
        return 1
    print_summary(result)
    run = result.metrics["run"]
    if run["status"] == "failed":
        events = result.metrics.get("safety_events") or []
        what = describe_event(events[0]) if events else "a safety limit was breached"
        print(
            f"error: {args.scenario}: the safety monitor stopped the arm ({what}); results "
            f"up to t = {run['simulated_time']:.3f} s in {args.out}",
            file=sys.stderr,
        )
        return 1
    if run["status"] == "interrupted":
        print(
            f"interrupted at t = {run['simulated_time']:.3f} s: what was simulated is in "
            f"{args.out} (status interrupted)",
            file=sys.stderr,
        )
        return 130
    fails = result.metrics["floors_missed"]
    if fails:
        print("floors missed:\n  " + "\n  ".join(fails))
    else:
        print("all floors met")
    return 1 if args.check and fails else 0


def settings_from_args(args) -> dict:
    """The dotted scenario settings of ``--profile`` and then ``--set`` (which wins)."""
    from pa_drake.scenario import PROFILES
    from pa_drake.sweep.spec import parse_setting

    return {**PROFILES[args.profile], **dict(parse_setting(t) for t in args.set or [])}


def add_settings_options(parser, what: str) -> None:
    from pa_drake.scenario import PROFILES

    parser.add_argument(
        "--profile",
        choices=tuple(PROFILES),
        default="paper",
        help="'paper': the scenario as written (the paper's forms unless it sets others; "
        "default); 'general': every option of docs/design.md §8 set over it, for tasks and "
        "people beyond the paper's",
    )
    parser.add_argument(
        "--set",
        action="append",
        metavar="PATH=VALUE",
        help=f"set a scenario field in {what} (repeatable, after --profile), "
        "e.g. --set task.dmp.num_basis=80",
    )


def _cmd_sweep(args) -> int:
    import os

    from pa_drake.scenario import ScenarioError
    from pa_drake.sweep import load_sweep, run_study

    try:
        study = load_sweep(
            args.sweep, duration=args.duration, only=args.only, settings=settings_from_args(args)
        )
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = args.out or os.path.join("out", os.path.splitext(os.path.basename(args.sweep))[0])
    workers = args.workers or os.cpu_count() or 1
    invalid = sum(1 for r in study.runs if r.error)
    where = f"scheduler {args.scheduler}" if args.scheduler else f"{workers} local worker(s)"
    print(
        f"{study.path}: {len(study.runs)} runs ({invalid} invalid) on {where}, into {out}",
        flush=True,
    )
    try:
        outcome = run_study(
            study,
            out,
            workers=workers,
            scheduler=args.scheduler,
            keep_signals=args.keep_signals,
            progress=not args.quiet,
        )
    except OSError as e:
        print(f"error: cannot write the results into {out}: {e}", file=sys.stderr)
        return 2
    print(
        f"{outcome.count('ok')} ok ({outcome.skipped - invalid} finished before), "
        f"{outcome.floors_met} met every floor, {outcome.count('failed')} failed, "
        f"{outcome.count('invalid')} invalid"
    )
    for f in outcome.files:
        print(f"wrote {f}")
    if outcome.interrupted:
        print("interrupted: the same command runs the rest", file=sys.stderr)
        return 130
    return 1 if outcome.count("failed") or outcome.count("invalid") else 0


def _start_meshcat(args):
    """Meshcat on ``args.host``/``args.port``, or None after one line on stderr."""
    from pa_drake.viz import MeshcatHostError, start_meshcat

    try:
        return start_meshcat(host=args.host, port=args.port)
    except (RuntimeError, MeshcatHostError) as e:
        print(
            f"error: cannot start Meshcat on {args.host!r}:{args.port or 'auto'}: {e}",
            file=sys.stderr,
        )
        return None


def _cmd_teach(args) -> int:
    """Exit 0 after Quit; 2: bad input (scenario, options, Meshcat's host or port), nothing
    simulated; 130: interrupted (Ctrl-C; a recording not yet stopped is not written)."""
    import time

    from pa_drake.scenario import ScenarioError, load_scenario
    from pa_drake.teach import teach

    if not args.realtime_rate >= 0:
        print(
            f"error: --realtime-rate {args.realtime_rate} is out of range: must be >= 0 "
            "(0: as fast as possible)",
            file=sys.stderr,
        )
        return 2
    scenario = None
    if args.scenario is not None:
        from pa_drake.feasibility import check_feasible

        try:
            scenario = load_scenario(args.scenario)
            check_feasible(
                scenario, args.scenario
            )  # the gains, the table: what pa-drake run checks
        except ScenarioError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    meshcat = _start_meshcat(args)
    if meshcat is None:
        return 2
    print(
        f"Meshcat: {meshcat.web_url()}\n  Ctrl + left-drag the handle (or use a gamepad); "
        "buttons and keys under Open Controls: Reset (R), Start/stop recording (Space), "
        f"Free space / wiping (M), Quit (Q). Recordings go to {args.out}.",
        flush=True,
    )
    shown = [0.0]

    def show(status):
        now = time.perf_counter()
        if args.quiet or now - shown[0] < 0.5:
            return
        shown[0] = now
        sys.stderr.write(
            f"\r{status.mode:<10} t={status.time:7.1f} s  κ={status.kappa:.2f}  "
            f"Ω={status.omega:.3f} rad/s  |F|={float((status.hand_force**2).sum()) ** 0.5:5.1f} N"
            f"  {status.realtime_rate:4.2f}× real time{'  REC' if status.recording else ''}   "
        )
        sys.stderr.flush()

    try:
        written = teach(
            scenario, meshcat, out_dir=args.out, realtime_rate=args.realtime_rate, on_step=show
        )
    except KeyboardInterrupt:
        print("\ninterrupted (a recording not stopped is not written)", file=sys.stderr)
        return 130
    print()
    for folder in written:
        print(f"wrote {folder}")
    return 0


def _port(text: str) -> int:
    port = int(text)
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is out of range: must be in [1, 65535]")
    return port


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is out of range: must be >= 1")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text} is out of range: must be a number > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pa-drake",
        description="Progressive automation of periodic movements, simulated with Drake.",
    )
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an unexpected error"
    )
    sub = parser.add_subparsers(dest="command")
    sp = sub.add_parser(
        "params",
        help="print the parameters with their symbol, default, unit and range",
        description="Print the parameters of the method with their symbol, default, unit and "
        "valid range; --markdown adds what each does and where its default comes from "
        "(the table of docs/parameters.md).",
    )
    sp.add_argument(
        "filter",
        nargs="?",
        default=None,
        metavar="FILTER",
        help="only this system (role_allocation, oscillators, dmp, tank, impedance, "
        "force_control, operator) or the parameters whose name contains FILTER (any case)",
    )
    sp.add_argument(
        "--markdown",
        action="store_true",
        help="print the Markdown table of docs/parameters.md (with descriptions and sources)",
    )
    sp.set_defaults(func=_cmd_params)
    rp = sub.add_parser("run", help="simulate a scenario and write metrics, signals and plots")
    rp.add_argument("scenario", help="scenario YAML file (e.g. sims/free_space.yaml)")
    rp.add_argument("--out", default="out", help="output folder (default: out)")
    rp.add_argument(
        "--duration", type=_positive_float, default=None, help="simulate only this many seconds"
    )
    rp.add_argument(
        "--force",
        action="store_true",
        help="write into an output folder that holds another run's files (they are replaced)",
    )
    rp.add_argument("--quiet", action="store_true", help="no progress display")
    rp.add_argument(
        "--meshcat",
        action="store_true",
        help="show the run live in Meshcat (prints the URL) and write replay.html",
    )
    rp.add_argument(
        "--replay",
        action="store_true",
        help="record the run and write replay.html, a page that replays it offline "
        "(no need to open the live page)",
    )
    rp.add_argument(
        "--host",
        default="localhost",
        help="interface Meshcat listens on (default: localhost only; another "
        "interface, e.g. 0.0.0.0, serves the page to the network, with a "
        "warning)",
    )
    rp.add_argument(
        "--port",
        type=_port,
        default=None,
        help="Meshcat's port (default: the first free one from 7000)",
    )
    add_settings_options(rp, "the scenario")
    rp.add_argument(
        "--check",
        action="store_true",
        help="exit 1 when the run misses a floor (metrics.json: floors_missed)",
    )
    rp.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an unexpected error",
    )
    rp.set_defaults(func=_cmd_run)
    wp = sub.add_parser("sweep", help="run a parameter study (many scenarios) on Dask")
    wp.add_argument("sweep", help="sweep YAML file (e.g. sims/sweeps/intervention_timing.yaml)")
    wp.add_argument(
        "--out",
        default=None,
        help="output folder (default: out/<sweep file name>); a finished run in it "
        "with the same scenario is not run again",
    )
    wp.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="local worker processes (default: one per core)",
    )
    wp.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler to use instead of local workers "
        "(e.g. tcp://10.0.0.5:8786)",
    )
    wp.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        help="simulate only this many seconds in every run",
    )
    wp.add_argument(
        "--only",
        default=None,
        metavar="REGEX",
        help="run only the runs whose case name, group or run id matches REGEX",
    )
    add_settings_options(wp, "the base of every run (a case's own value wins)")
    wp.add_argument("--keep-signals", action="store_true", help="also write each run's signals.npz")
    wp.add_argument("--quiet", action="store_true", help="no progress display")
    wp.set_defaults(func=_cmd_sweep)
    tp = sub.add_parser(
        "teach", help="teach the simulated arm yourself, live in the browser (docs/teach.md)"
    )
    tp.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="scenario YAML whose task to teach (default: free space; its segments are not used)",
    )
    tp.add_argument(
        "--out", default="out/teach", help="folder of the recordings (default: out/teach)"
    )
    tp.add_argument(
        "--host", default="localhost", help="interface Meshcat listens on (default: localhost only)"
    )
    tp.add_argument(
        "--port",
        type=_port,
        default=None,
        help="Meshcat's port (default: the first free one from 7000)",
    )
    tp.add_argument(
        "--realtime-rate",
        type=float,
        default=1.0,
        help="target real-time rate (default: 1; 0: as fast as possible)",
    )
    tp.add_argument("--quiet", action="store_true", help="no status line")
    tp.set_defaults(func=_cmd_teach)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command; an unexpected error prints one line (its traceback with --debug) and
    exits 1, Ctrl-C outside a simulation exits 130."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if getattr(args, "debug", False):
            raise
        print(
            f"error: {type(e).__name__}: {e} (run with --debug for the traceback)", file=sys.stderr
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
