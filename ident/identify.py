"""``python -m hmgen.ident.identify``: base parameters and friction from a measurement CSV.

    python -m hmgen.ident.identify --data run.csv --geometry params/table1.toml --out out/id \\
        [--validate run2.csv] [--mechanism fivebar] [--mode 1] [--cutoff HZ] [--decimation K]
        [--coulomb-eps RAD_PER_S] [--accept-misfit]

Writes DIR/identified.json, DIR/identified.toml (one physical realisation),
DIR/torque_fit.png (and torque_validation.png), DIR/report.md.  See
:mod:`ident.identification` for the method.  Exit codes: 0 ok, 2 bad input or
data that cannot be identified, an --out that cannot be written (one line
on stderr); 4 writing the results failed (nothing is left behind).

Data the fitted model does not explain to the measurement noise (columns
swapped, the geometry file's lengths not the machine's, another mechanism's
record) are refused with the likely cause (:mod:`ident.identification.consistency`);
``--accept-misfit`` writes the results anyway, the cause in a warning and in
the report.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from hmgen.runtime.measured_csv import coordinate_units
from hmgen.runtime.packaged import arg_type
from hmgen.runtime.errors import HmgenError, InvalidParametersError, OutputDirectoryError, OutputWriteError
from .identification import data, estimate, outputs, pipeline
from hmgen.ident.identification.consistency import ModelMismatchError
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
    ap.add_argument("--accept-misfit", action="store_true",
                    help="write the results even where the model does not explain the data to the noise")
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
    check_options(args)
    check_out(args.out)
    lib = library(mechanism)
    p = load_params(args.geometry, lib.prefix, lib=lib, check_geometry=False)
    q_units = coordinate_units(lib.meta, lib.q_names)
    meas = data.read_csv(args.data, lib.q_names, q_units=q_units)
    check_torques(meas)
    check_units(meas)
    try:
        ident = pipeline.identify(lib, meas, p, args.mode, args.cutoff, args.decimation, args.coulomb_eps,
                                  accept_misfit=args.accept_misfit)
        val = pipeline.validate(ident, data.read_csv(args.validate, lib.q_names, q_units=q_units)) if args.validate else None
    except np.linalg.LinAlgError as exc:
        raise data.DataError(f"{args.data}: the least-squares problem cannot be solved ({exc}); "
                             "the torques or the motion carry no information on the parameters") from None
    except ModelMismatchError as exc:
        raise ModelMismatchError(f"{exc} (--accept-misfit writes the results anyway)", exc.verdict) from None
    if ident.consistency is not None and not ident.consistency.consistent:
        print(f"hmgen identify: warning: {ident.consistency.cause}", file=sys.stderr)
    return write_staged(args.out, lambda tmp: outputs.write(tmp, ident, args.geometry, val))


def check_options(args) -> None:
    """Refuse option values no identification can use (one line naming the option)."""
    if not (math.isfinite(args.coulomb_eps) and args.coulomb_eps > 0):
        raise InvalidParametersError(f"--coulomb-eps must be a finite number > 0 rad/s, got {args.coulomb_eps}")
    if args.decimation is not None and args.decimation < 1:
        raise InvalidParametersError(f"--decimation must be an integer >= 1 (keep every K-th sample), "
                                     f"got {args.decimation}")
    if args.cutoff is not None and not (math.isfinite(args.cutoff) and args.cutoff > 0):
        raise InvalidParametersError(f"--cutoff must be a finite frequency > 0 Hz, got {args.cutoff}")


def check_out(out) -> None:
    """Refuse an --out that cannot take the results, before any work."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputDirectoryError(f"--out {out}: exists and is not a folder")
    parent = out if out.is_dir() else out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputDirectoryError(f"--out {out}: {parent} cannot be written")


def check_torques(meas) -> None:
    """A torque column that never changes carries no information (and an all-zero one makes LAPACK fail)."""
    for j, name in enumerate(meas.tau_names):
        col = meas.tau[:, j]
        if not np.any(col != col[0]):
            raise data.DataError(f"{meas.path}: column {name} is constant ({col[0]:g}) over all {len(col)} rows: "
                                 "no torque was measured, nothing to identify")


#: Above this joint speed [rad/s] (about 4800 rpm) a record is taken to be in degrees.
MAX_SPEED = 500.0
#: A sampling period above this [s] is taken to be a time column in milliseconds.
MAX_DT = 0.1


def check_units(meas) -> None:
    """Refuse a record whose angles or time are in the wrong unit, naming the likely cause."""
    dq = np.diff(meas.q, axis=0)
    if dq.size:
        k, j = np.unravel_index(int(np.argmax(np.abs(dq))), dq.shape)
        jump = float(dq[k, j])
        if abs(jump) > np.pi and np.any(np.abs(meas.q[:, j]) <= np.pi + 1e-9):
            raise data.DataError(f"{meas.path}: column {meas.q_names[j]} jumps by {jump:.3g} rad between rows "
                                 f"{k + 2} and {k + 3}: encoder angles wrapped to [-pi, pi)? unwrap them "
                                 "(numpy.unwrap) before identifying")
    if meas.dt > MAX_DT:
        raise data.DataError(f"{meas.path}: column t: samples {meas.dt:g} s apart ({1 / meas.dt:.3g} Hz), too slow "
                             "for the dynamics: is t in milliseconds? give it in seconds")
    speed = np.abs(dq).max(axis=0) / meas.dt if dq.size else np.zeros(0)
    for j, v in enumerate(speed):
        if v > MAX_SPEED:
            raise data.DataError(f"{meas.path}: column {meas.q_names[j]} moves at up to {v:.3g} rad/s, beyond "
                                 f"{MAX_SPEED:g} rad/s: are the angles in degrees? give them in radians")


def write_staged(out, write):
    """Run ``write(folder)`` into a hidden folder beside ``out``, then move the
    files into ``out``; on any failure nothing is left behind."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        doc = write(tmp)
        out.mkdir(exist_ok=True)
        for f in tmp.iterdir():
            os.replace(f, out / f.name)
        if not (tmp / "identified.toml").exists() and doc.get("realisation") is False:
            (out / "identified.toml").unlink(missing_ok=True)  # a stale realisation must not pass for this one's
        return doc
    except OSError as exc:
        raise OutputWriteError(f"--out {out}: writing the results failed: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    try:
        args = parser().parse_args(argv)
        doc = run(args)
    except _UsageError as exc:
        print(f"hmgen identify: {exc}", file=sys.stderr)
        return 2
    except OutputWriteError as exc:
        print(f"hmgen identify: {exc}", file=sys.stderr)
        return 4
    except (HmgenError, FilterError, FileNotFoundError, ValueError) as exc:
        print(f"hmgen identify: {exc}", file=sys.stderr)
        return 2
    print(f"identified {len(doc['theta'])} base parameters and {len(doc['friction'])} friction coefficients "
          f"from {doc['samples_used']} samples (condition number {doc['condition_number']:.3g}); "
          f"{'parameter file written' if doc['realisation'] else 'no physical realisation: ' + doc['realisation_error']}"
          f" -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
