"""Command-line entry point: ``pa-drake``."""

import argparse
import sys


def _cmd_params(args) -> int:
    from pa_drake import params as p

    rows = []
    for cls in (p.OscillatorParams, p.DmpParams, p.RoleAllocationParams, p.TankParams,
                p.ForceControlParams):
        rows.extend(cls.doc_rows())
    print("| parameter | symbol | default | unit | valid range | what it does | source |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| `{r['name']}` | {r['symbol']} | {r['default']} | {r['unit']} | {r['range']} "
              f"| {r['doc']} | {r['source']} |")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pa-drake",
        description="Progressive automation of periodic movements, simulated with Drake.")
    sub = parser.add_subparsers(dest="command")
    sp = sub.add_parser("params", help="print every parameter with its symbol, default and range")
    sp.set_defaults(func=_cmd_params)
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
