"""Command line: ``python -m sim run SCENARIO --out DIR``.

Exit status: 0 all cases complete; 2 refused (unverified library, invalid
scenario or parameters, missing library); 3 a case faulted (its partial
trajectory is written, marked incomplete).
"""

from __future__ import annotations

import argparse
import sys

from .run import Paths, main_run


def main(argv=None) -> int:
    d = Paths()
    ap = argparse.ArgumentParser(prog="python -m sim", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate every case of a scenario")
    r.add_argument("scenario", help="scenario TOML (e.g. sim/scenarios/paper.toml)")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--lib", default=str(d.lib), help="libfivebar.so (default: %(default)s)")
    r.add_argument("--hmsim", default=str(d.hmsim), help="libhmsim.so, the C loop (default: %(default)s)")
    r.add_argument("--generated", default=str(d.generated), help="generated sources (default: %(default)s)")
    r.add_argument("--stamp", default=str(d.stamp), help="verification stamp (default: %(default)s)")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--params", action="append", metavar="KEY=FILE",
                   help="replace the parameter file of [models] KEY (plant, true, estimated, ...); repeatable")
    args = ap.parse_args(argv)
    return main_run(args)


if __name__ == "__main__":
    sys.exit(main())
