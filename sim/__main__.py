"""Command line: ``python -m hmgen.sim run SCENARIO --out DIR``, and the tools
that parses its own arguments, ``animate``.  The other tools left sim/ for
ident/, design/ and studies/; ``hmgen <tool>`` runs each (``hmgen sim
<tool>`` still does, with a note).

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

from hmgen.runtime.packaged import arg_type
from hmgen.cli import MOVED_FROM_SIM
from hmgen import cli

from .run import main_run

# Subcommands implemented by a module's own main(argv) -> exit code.
TOOLS = {
    "animate": ("hmgen.sim.animate", "a GIF of a run: links, output path, motor torques"),
}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in TOOLS:
        return importlib.import_module(TOOLS[argv[0]][0]).main(argv[1:])
    if argv and argv[0] in MOVED_FROM_SIM:
        # `python -m hmgen identify ...`: the command lives at hmgen's top level now.
        return cli.main(argv)
    ap = argparse.ArgumentParser(prog="hmgen sim", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (_, what) in TOOLS.items():
        sub.add_parser(name, help=what, add_help=False)
    r = sub.add_parser("run", help="simulate every case of a scenario")
    r.add_argument("scenario", type=arg_type("scenario"),
                   help="scenario TOML, or a packaged name (e.g. paper; `hmgen scenarios` lists them)")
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
                        "noise and delay), the CSV `python -m hmgen identify --data` reads")
    r.add_argument("--measured-case", metavar="NAME",
                   help="the case --measured-csv writes (default: the scenario's only case)")
    args = ap.parse_args(argv)
    return main_run(args)


if __name__ == "__main__":
    sys.exit(main())
