"""``python -m hmgen.crosscheck --out DIR``: write DIR/paper_crosscheck.json and DIR/paper_crosscheck.md."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import compare, context, report
from .meta import META_PATH, MetaError


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen crosscheck", description=__doc__)
    ap.add_argument("--out", default="docs", help="output folder (default: docs)")
    ap.add_argument("--fast", action="store_true",
                    help="fewer sampled states and no symbolic simplification (quick looks; not for docs/)")
    ap.add_argument("--meta", default=str(META_PATH), help=f"generated meta file (default: {META_PATH})")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    from hmgen.runtime.errors import InvalidParametersError

    try:
        ctx = context.build(context.FAST if args.fast else context.FULL, meta_path=args.meta)
    except (MetaError, InvalidParametersError) as exc:
        print(f"crosscheck: {exc}", file=sys.stderr)
        return 2
    results = compare.run(ctx)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "paper_crosscheck.json").write_text(report.to_json(results), encoding="utf-8")
    (out / "paper_crosscheck.md").write_text(report.to_markdown(results, ctx.parameter_order()), encoding="utf-8")
    if not args.quiet:
        n = {s: sum(1 for r in results if r["status"] == s) for s in ("agrees", "disagrees", "not-checkable")}
        print(f"crosscheck: {len(results)} items, {n['agrees']} agree, {n['disagrees']} disagree, "
              f"{n['not-checkable']} not checkable ({time.perf_counter() - t0:.1f} s) -> {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
