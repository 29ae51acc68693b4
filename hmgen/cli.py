"""The ``hmgen`` command: one entry point for the whole toolchain.

Each subcommand is the tool that ``make`` runs, with its own ``--help``.

Exit status (every subcommand): 0 success; 2 refused before doing the work
(bad arguments or input, an unverified or missing library; the reason is
one line on stderr); 3 a simulation case faulted (its partial trajectory is
written, marked incomplete); 4 writing the outputs failed; 1 a check did not
pass (``verify``: the gate failed).
"""

from __future__ import annotations

import importlib
import os
import sys

# name -> (module with main(argv) -> int, prefix argv, one line of help).
COMMANDS = {
    "derive": ("hmgen.codegen.__main__", [], "derive a mechanism and write its C into --out"),
    "verify": ("hmgen.verify.gate", [], "the gate: compiled C against the independent reference"),
    "sim": ("hmgen.sim.__main__", [], "closed-loop simulation (sim run) and animation (sim animate)"),
    "identify": ("hmgen.ident.identify", [], "base parameters and friction from a measured CSV"),
    "excite": ("hmgen.ident.excite", [], "an excitation trajectory for identification"),
    "design": ("hmgen.design.motion", [], "optimal servo motion for a required output motion"),
    "design-machine": ("hmgen.design.machine.__main__", [],
                       "co-design the machine: linkage, counterweights, flywheel and servo motion for a task"),
    "servo-motion": ("hmgen.design.servo_motion", [], "the servo motion that gives the output a law (e.g. a dwell)"),
    "sweep": ("hmgen.studies.sweep", [], "grid or Monte Carlo studies, on all cores or Dask"),
    "hybrid-vs-direct": ("hmgen.studies.hybrid_vs_direct", [],
                         "servo torque, power and energy: hybrid machine vs direct drive"),
    "cv-fluctuation": ("hmgen.studies.cv_fluctuation", [], "the CV motor's speed fluctuation against flywheel inertia"),
    "identified-control": ("hmgen.studies.identified_control", [],
                           "identify the five-bar from a simulated experiment and control it with the result"),
    "fmu": ("hmgen.fmi.__main__", [], "a Functional Mock-up Unit (FMI 2 or 3) of a mechanism or a controller"),
    "crosscheck": ("hmgen.crosscheck.__main__", [], "the paper's equations against the derivation"),
    "bench": ("hmgen.bench.__main__", [], "benchmarks against a baseline and peers"),
}

# `hmgen sim <tool>` before the tools left sim/: still accepted, with a note
# on stderr that names the command's new place.
MOVED_FROM_SIM = ("identify", "excite", "design", "servo-motion", "sweep", "hybrid-vs-direct", "cv-fluctuation",
                  "identified-control")


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: hmgen [--version] COMMAND [ARGS...]", "",
             "Verified, embeddable C for the dynamics of hybrid machines.", "", "commands:"]
    lines += [f"  {n:<{width}}  {what}" for n, (_, _, what) in COMMANDS.items()]
    lines += ["  " + "scenarios".ljust(width) + "  list the packaged scenarios (sim run accepts their names)", ""]
    lines += [line.strip() for line in __doc__.split("\n\n")[2].splitlines()]
    lines += ["", "`hmgen COMMAND --help` gives each command's arguments."]
    return "\n".join(lines)


def _packaged_scenario(argv: list[str]) -> list[str]:
    """``sim run paper`` -> ``sim run <the packaged paper.toml>``."""
    import hmgen
    if len(argv) >= 2 and argv[0] == "run" and not argv[1].startswith("-"):
        try:
            argv = [argv[0], str(hmgen.scenario_path(argv[1])), *argv[2:]]
        except FileNotFoundError:
            pass  # `sim run` reports the missing file itself
    return argv


def main(argv=None) -> int:
    try:
        return _main(argv)
    except BrokenPipeError:
        # The reader went away (`hmgen scenarios | head`): that ends the
        # listing, as it ends `ls`, without a traceback. Python flushes
        # stdout again at exit, so point it at /dev/null first.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _main(argv) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        import hmgen
        print(f"hmgen {hmgen.__version__}")
        return 0
    if argv[0] == "scenarios":
        # Scenarios first, as before (name<TAB>path); then every other
        # packaged input by kind (name<TAB>path<TAB>kind): the tools take
        # each by its name.
        import hmgen
        from hmgen.runtime.packaged import packaged
        for name, path in hmgen.scenarios().items():
            print(f"{name}\t{path}")
        for kind, what in (("spec", "design spec (hmgen design NAME)"), ("sweep", "sweep (hmgen sweep NAME)"),
                           ("params", "parameter set (--params NAME)")):
            for name, path in packaged(kind).items():
                print(f"{name}\t{path}\t{what}")
        return 0
    if argv[0] not in COMMANDS:
        print(f"hmgen: unknown command {argv[0]!r}; commands: {', '.join([*COMMANDS, 'scenarios'])}",
              file=sys.stderr)
        return 2
    if argv[0] == "sim" and len(argv) > 1 and argv[1] in MOVED_FROM_SIM:
        print(f"hmgen: `hmgen sim {argv[1]}` is now `hmgen {argv[1]}`", file=sys.stderr)
        argv = argv[1:]
    module, prefix, _ = COMMANDS[argv[0]]
    rest = argv[1:]
    if argv[0] == "sim":
        rest = _packaged_scenario(rest)
    # Each tool's usage line names itself; show the command the user typed.
    sys.argv[0] = "hmgen " + argv[0]
    code = importlib.import_module(module).main(prefix + rest)
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
