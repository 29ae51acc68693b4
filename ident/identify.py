"""``python -m hmgen.ident.identify``: base parameters and friction from a measurement CSV.

    python -m hmgen.ident.identify --data run.csv --geometry params/table1.toml --out out/id \\
        [--validate run2.csv] [--mechanism fivebar] [--mode 1] [--cutoff HZ] [--decimation K]
        [--coulomb-eps RAD_PER_S]

Writes DIR/identified.json, DIR/identified.toml (one physical realisation),
DIR/torque_fit.png (and torque_validation.png), DIR/report.md.  See
:mod:`ident.identification` for the method.  Exit codes: 0 ok, 2 bad input or
data that cannot be identified (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.errors import HmgenError, InvalidParametersError
from .identification import data, estimate, outputs, pipeline
from hmgen.ident.identification.filtering import FilterError


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="hmgen identify", description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="measurement CSV: t,<q_ind...>,tau1..")
    ap.add_argument("--geometry", required=True, type=arg_type("params"),
                    help="parameter TOML (or a packaged name, e.g. table1): lengths and g used, inertial values = prior")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--validate", help="second CSV to predict with the identified model")
    ap.add_argument("--mechanism", help="generated mechanism (default: the geometry file's, else fivebar)")
    ap.add_argument("--mode", type=int, default=1, help="assembly mode (default +1)")
    ap.add_argument("--cutoff", type=float, help="low-pass cut-off [Hz] (default: chosen from the data)")
    ap.add_argument("--decimation", type=int, help="keep every K-th sample (default: to about 2x the cut-off)")
    ap.add_argument("--coulomb-eps", type=float, default=estimate.COULOMB_EPS,
                    help=f"smooth-Coulomb velocity scale [rad/s] (default {estimate.COULOMB_EPS})")
    return ap


def run(args) -> dict:
    from hmgen.runtime.binding import library
    from hmgen.runtime.params import load_params
    import tomllib

    mechanism = args.mechanism
    if mechanism is None:
        try:
            with open(args.geometry, "rb") as fh:
                mechanism = tomllib.load(fh).get("mechanism")
        except (OSError, tomllib.TOMLDecodeError):
            mechanism = None  # load_params below reports the file's problem
    lib = library(mechanism)
    p = load_params(args.geometry, lib.prefix, lib=lib, check_geometry=False)
    if args.coulomb_eps <= 0:
        raise InvalidParametersError(f"--coulomb-eps must be > 0 rad/s, got {args.coulomb_eps}")
    meas = data.read_csv(args.data, lib.q_names)
    ident = pipeline.identify(lib, meas, p, args.mode, args.cutoff, args.decimation, args.coulomb_eps)
    val = pipeline.validate(ident, data.read_csv(args.validate, lib.q_names)) if args.validate else None
    return outputs.write(args.out, ident, args.geometry, val)


def main(argv=None) -> int:
    try:
        args = parser().parse_args(argv)
        doc = run(args)
    except _UsageError as exc:
        print(f"python -m hmgen.ident.identify: {exc}", file=sys.stderr)
        return 2
    except (HmgenError, FilterError, FileNotFoundError, ValueError) as exc:
        print(f"python -m hmgen.ident.identify: {exc}", file=sys.stderr)
        return 2
    print(f"identified {len(doc['theta'])} base parameters and {len(doc['friction'])} friction coefficients "
          f"from {doc['samples_used']} samples (condition number {doc['condition_number']:.3g}); "
          f"{'parameter file written' if doc['realisation'] else 'no physical realisation: ' + doc['realisation_error']}"
          f" -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
