"""``hmgen fmu``: write an FMU for a registered mechanism (docs/fmi.md)."""

from __future__ import annotations

import argparse
import sys

from .variables import LAWS


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line on stderr, exit 2, as every hmgen command
        print(f"{self.prog}: {message}", file=sys.stderr)
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="hmgen fmu", description="Write a plant or controller FMU for a mechanism.")
    ap.add_argument("--mechanism", required=True, help="a registered mechanism (hmgen.mechanisms())")
    ap.add_argument("--out", required=True, help="the .fmu file to write")
    ap.add_argument("--params", help="parameter file: the plant's, or with --controller the controller's model "
                                     "(default: the scenario's)")
    ap.add_argument("--fmi", choices=("2", "3"), default="2", help="FMI version (default 2)")
    ap.add_argument("--kind", choices=("me", "cs", "both"), default="both",
                    help="Model Exchange, Co-Simulation or both in one FMU (default both)")
    ap.add_argument("--controller", choices=LAWS, help="write this control law's FMU instead of the plant")
    ap.add_argument("--scenario", help="scenario (name or file) for the defaults (default: the mechanism's)")
    ap.add_argument("--case", help="with --controller: the scenario case whose gains and model to take")
    ap.add_argument("--mode", type=int, help="assembly mode (default: the scenario's)")
    ap.add_argument("--q0", type=_floats, help="start angles, comma-separated (default: the scenario's)")
    ap.add_argument("--dq0", type=_floats, help="start rates, comma-separated (default: the scenario's)")
    ap.add_argument("--step", type=float, help="the plant's internal RK4 step [s] (default: the scenario's)")
    ap.add_argument("--gain", action="append", default=[], metavar="NAME=V1,V2,...",
                    help="a controller gain by the law's argument name (Kp, Kv, P, Ks, phi, KD, Gamma); repeatable")
    ap.add_argument("--cache", help="object cache folder shared between builds")
    return ap


def main(argv=None) -> int:
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a refused option (2), as a return code
        return int(e.code or 0)
    from hmgen import HmgenError

    from .fmu import build_fmu
    gains = {}
    for g in args.gain:
        name, eq, values = g.partition("=")
        try:
            gains[name] = float(values) if name == "phi" else _floats(values)
        except (ValueError, argparse.ArgumentTypeError):
            eq = ""
        if not eq or not name:
            print(f"hmgen fmu: --gain {g!r}: expected NAME=V1,V2,...", file=sys.stderr)
            return 2
    try:
        out = build_fmu(args.mechanism, args.out, params=args.params, fmi_version=int(args.fmi), kind=args.kind,
                        controller=args.controller, scenario=args.scenario, case=args.case, mode=args.mode,
                        q0=args.q0, dq0=args.dq0, step=args.step, gains=gains or None,
                        cache_dir=args.cache)
    except (HmgenError, FileNotFoundError) as e:
        print(f"hmgen fmu: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
