"""Command-line entry point: ``pa-drake``."""

import argparse
import sys


def _cmd_params(args) -> int:
    from pa_drake import params as p
    from pa_drake import scenario as s

    rows = []
    for cls in (p.RoleAllocationParams, p.OscillatorParams, p.DmpParams, p.TankParams,
                p.ImpedanceParams, p.ForceControlParams, s.OperatorParams):
        rows.extend(cls.doc_rows())
    print("| parameter | symbol | default | unit | valid range | what it does | source |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| `{r['name']}` | {r['symbol']} | {r['default']} | {r['unit']} | {r['range']} "
              f"| {r['doc']} | {r['source']} |")
    return 0


def _cmd_run(args) -> int:
    import dataclasses

    from pa_drake.metrics import check_floors
    from pa_drake.run import print_summary, run_scenario
    from pa_drake.scenario import ScenarioError, load_scenario, validate_scenario

    try:
        scenario = load_scenario(args.scenario)
        if args.duration is not None:
            # A shorter run keeps the segments that start within it.
            kept = [g for g in scenario.segments if g.start < args.duration] or scenario.segments
            scenario = dataclasses.replace(scenario, duration=args.duration, segments=kept)
            validate_scenario(scenario, f"{args.scenario} (--duration)")
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    meshcat = None
    if args.meshcat or args.replay:
        from pa_drake.viz import start_meshcat
        try:
            meshcat = start_meshcat(host=args.host, port=args.port)
        except RuntimeError as e:
            print(f"error: cannot start Meshcat on {args.host}:{args.port or 'auto'}: {e}",
                  file=sys.stderr)
            return 2
        if args.meshcat:
            print(f"Meshcat: {meshcat.web_url()}", flush=True)
    result = run_scenario(scenario, args.out, progress=not args.quiet, meshcat=meshcat)
    print_summary(result)
    fails = check_floors(result.metrics)
    if fails:
        print("floors missed:\n  " + "\n  ".join(fails))
    else:
        print("all floors met")
    return 0


def _port(text: str) -> int:
    port = int(text)
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is out of range: must be in [1, 65535]")
    return port


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pa-drake",
        description="Progressive automation of periodic movements, simulated with Drake.")
    sub = parser.add_subparsers(dest="command")
    sp = sub.add_parser("params", help="print every parameter with its symbol, default and range")
    sp.set_defaults(func=_cmd_params)
    rp = sub.add_parser("run", help="simulate a scenario and write metrics, signals and plots")
    rp.add_argument("scenario", help="scenario YAML file (e.g. sims/free_space.yaml)")
    rp.add_argument("--out", default="out", help="output folder (default: out)")
    rp.add_argument("--duration", type=float, default=None,
                    help="simulate only this many seconds")
    rp.add_argument("--quiet", action="store_true", help="no progress display")
    rp.add_argument("--meshcat", action="store_true",
                    help="show the run live in Meshcat (prints the URL) and write replay.html")
    rp.add_argument("--replay", action="store_true",
                    help="record the run and write replay.html, a page that replays it offline "
                         "(no need to open the live page)")
    rp.add_argument("--host", default="localhost",
                    help="interface Meshcat listens on (default: localhost only)")
    rp.add_argument("--port", type=_port, default=None,
                    help="Meshcat's port (default: the first free one from 7000)")
    rp.set_defaults(func=_cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
