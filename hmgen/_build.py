"""Build and verify the C libraries inside a package tree (``pip install``).

``make`` does this in a checkout.  A wheel has no make, so its build step
runs ``python -m hmgen._build ROOT``: it compiles, for every registered
mechanism, ``lib<p>.so`` (the generated sources alone), ``libhmsim_<p>.so``
(the C loop) and ``libhmbatch_<p>.so`` (the batch API) into ``ROOT/build``,
then runs the verification gate on each, which writes the stamp that
``hmgen.sim`` requires.  A mechanism whose gate fails has no stamp, so the
package refuses to simulate with it, as a checkout would.
"""

from __future__ import annotations

import sys
import time


def build_all(log=print) -> list[str]:
    from hmgen.codegen import cbuild
    from hmgen.runtime import batch
    from hmgen.sim import cloop
    from hmgen.verify import gate

    failed = []
    for name in cbuild.mechanisms():
        t0 = time.perf_counter()
        p = cbuild.paths(name)
        cbuild.compile_shared(p.sources, p.lib, include=[p.generated])
        cloop.build_library(name=name)
        batch.build_library(name=name)
        if gate.main(["--mechanism", name]) != 0:
            failed.append(name)
        log(f"hmgen build: {name} in {time.perf_counter() - t0:.1f} s")
    return failed


def main() -> int:
    failed = build_all()
    if failed:
        print(f"hmgen build: the gate failed for {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
