"""Command line: ``python -m hmgen.sim run SCENARIO --out DIR``, and the tools
that parse their own arguments: ``identify``, ``excite``, ``sweep``, ``servo-motion``, ``design``,
``hybrid-vs-direct``, ``animate``, ``cv-fluctuation`` (see each one's ``--help``).

Exit status: 0 all cases complete; 2 refused before simulating (unverified
library, invalid scenario or parameters, missing library, trajectories too
large for the memory, an --out that cannot take the run); 3 a case faulted
(its partial trajectory is written, marked incomplete); 4 writing the
outputs failed (--out keeps what it held).  Errors and warnings go to
stderr, one line each.
"""

from __future__ import annotations

import argparse
import sys

import importlib

from .run import main_run

# Subcommands implemented by a module's own main(argv) -> exit code.
TOOLS = {
    "identify": ("hmgen.sim.identify", "base parameters and friction from a measured CSV, with standard errors"),
    "identified-control": ("hmgen.sim.identified_control",
                           "identify the five-bar from a simulated experiment and control it with the result"),
    "excite": ("hmgen.sim.excite", "an excitation trajectory that keeps the regressor well conditioned"),
    "sweep": ("hmgen.sim.sweep", "grid or Monte Carlo studies of a scenario, on all cores or Dask"),
    "servo-motion": ("hmgen.sim.servo_motion", "the servo motion that gives the output a law (e.g. a dwell)"),
    "design": ("hmgen.sim.design", "optimal servo motion for a required output motion (CasADi + IPOPT)"),
    "hybrid-vs-direct": ("hmgen.sim.hybrid_vs_direct", "servo torque, power and energy: hybrid machine vs direct drive"),
    "animate": ("hmgen.sim.animate", "a GIF of a run: links, output path, motor torques"),
    "cv-fluctuation": ("hmgen.sim.cv_fluctuation", "the CV motor's speed fluctuation against flywheel inertia"),
}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in TOOLS:
        return importlib.import_module(TOOLS[argv[0]][0]).main(argv[1:])
    ap = argparse.ArgumentParser(prog="python -m hmgen.sim", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (_, what) in TOOLS.items():
        sub.add_parser(name, help=what, add_help=False)
    r = sub.add_parser("run", help="simulate every case of a scenario")
    r.add_argument("scenario", help="scenario TOML (e.g. sim/scenarios/paper.toml)")
    r.add_argument("--out", required=True,
                   help="output directory; a previous run there is replaced whole (other content needs --force)")
    own = "(default: the scenario's mechanism's, see codegen/cbuild.py)"
    r.add_argument("--lib", help=f"lib<p>.so {own}")
    r.add_argument("--hmsim", help=f"libhmsim_<p>.so, the C loop {own}")
    r.add_argument("--generated", help=f"generated sources {own}")
    r.add_argument("--stamp", help=f"verification stamp {own}")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--csv", action="store_true",
                   help="also write trajectories/<case>.csv (every output_every-th sample)")
    r.add_argument("--force", action="store_true",
                   help="replace --out even if it holds files that are not a previous run's")
    r.add_argument("--params", action="append", metavar="KEY=FILE",
                   help="replace the parameter file of [models] KEY (plant, true, estimated, ...); repeatable")
    r.add_argument("--measured-csv", metavar="FILE",
                   help="also write what the sensors log for one case (t,<q>,tau1.. with [sensors]' quantisation, "
                        "noise and delay), the CSV `python -m hmgen.sim identify --data` reads")
    r.add_argument("--measured-case", metavar="NAME",
                   help="the case --measured-csv writes (default: the scenario's only case)")
    args = ap.parse_args(argv)
    return main_run(args)


if __name__ == "__main__":
    sys.exit(main())
