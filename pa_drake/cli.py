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
            scenario = dataclasses.replace(scenario, duration=args.duration)
            validate_scenario(scenario, f"{args.scenario} (--duration)")
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    result = run_scenario(scenario, args.out, progress=not args.quiet)
    print_summary(result)
    fails = check_floors(result.metrics)
    if fails:
        print("floors missed:\n  " + "\n  ".join(fails))
    else:
        print("all floors met")
    return 0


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
