"""``python -m hmgen.codegen --out generated``: regenerate the C library sources."""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

from . import cbuild
from .generate import generate


def _mechanism(spec: str):
    """``package.module:NAME`` -> (the Mechanism, the module's file path)."""
    mod_name, _, attr = spec.partition(":")
    mod = importlib.import_module(mod_name)
    # The path as it is in the checkout (hmgen.derive... lives in derive/).
    return getattr(mod, attr), mod_name.removeprefix("hmgen.").replace(".", "/") + ".py"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hmgen.codegen", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("generated"), help="output folder")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--timings-json", type=Path, help="also write the stage timings and op counts here")
    ap.add_argument("--mechanism", default=None,
                    help="mechanism description as module:NAME, or a registered name "
                         f"({', '.join(cbuild.mechanisms())}); default: {cbuild.default_mechanism()}")
    args = ap.parse_args(argv)
    spec = args.mechanism or cbuild.default_mechanism()
    mech, source = _mechanism(cbuild.mechanisms().get(spec, spec))
    info = generate(mech, source, args.out, quiet=args.quiet)
    if args.timings_json:
        args.timings_json.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
