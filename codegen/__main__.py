"""``python -m codegen --out generated``: regenerate the C library sources."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from derive.mechanisms.fivebar import FIVEBAR

from .generate import generate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("generated"), help="output folder")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--timings-json", type=Path, help="also write the stage timings and op counts here")
    args = ap.parse_args(argv)
    info = generate(FIVEBAR, "derive/mechanisms/fivebar.py", args.out, quiet=args.quiet)
    if args.timings_json:
        args.timings_json.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
