"""``hmgen derive --mechanism NAME`` (also ``python -m hmgen.codegen``): regenerate the C library sources."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from . import cbuild
from .generate import generate


class DescriptionError(ValueError):
    """``--mechanism`` names no importable Mechanism (one line, names the spec)."""


def _mechanism(spec: str):
    """``package.module:NAME`` -> (the Mechanism, the module's file path).

    The path is repository-relative for a description in the checkout (what
    the banner prints and the inputs hash reads), absolute for a user's own
    module elsewhere."""
    from hmgen.derive.mechanism import Mechanism

    mod_name, _, attr = spec.partition(":")
    if not attr:
        raise DescriptionError(f"--mechanism {spec!r}: give a registered name ({', '.join(cbuild.mechanisms())}) "
                               "or module:NAME")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as e:
        raise DescriptionError(f"--mechanism {spec!r}: cannot import {mod_name!r} ({e})") from None
    mech = getattr(mod, attr, None)
    if not isinstance(mech, Mechanism):
        raise DescriptionError(f"--mechanism {spec!r}: {mod_name}.{attr} is "
                               f"{'missing' if mech is None else type(mech).__name__}, not a Mechanism")
    path = Path(mod.__file__).resolve()
    try:
        return mech, str(path.relative_to(cbuild.REPO))
    except ValueError:
        return mech, str(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen derive", description=__doc__)
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: generated/<mechanism>/)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--timings-json", type=Path, help="also write the stage timings and op counts here")
    ap.add_argument("--mechanism", default=None,
                    help="mechanism description as module:NAME, or a registered name "
                         f"({', '.join(cbuild.mechanisms())}); default: {cbuild.default_mechanism()}")
    args = ap.parse_args(argv)
    spec = args.mechanism or cbuild.default_mechanism()
    try:
        mech, source = _mechanism(cbuild.mechanisms().get(spec, spec))
    except DescriptionError as e:
        print(f"hmgen derive: {e}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else cbuild.generated_dir(spec if spec in cbuild.mechanisms() else mech.name)
    info = generate(mech, source, out, quiet=args.quiet)
    if args.timings_json:
        args.timings_json.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
