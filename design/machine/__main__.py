"""``hmgen design-machine SPEC --out DIR``: co-design a hybrid machine and prove it on the verified C.

Exit: 0 done; 2 a bad spec or no feasible design (one line on stderr); 3 the proof's C loop faulted;
4 writing the outputs failed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen design-machine", description=__doc__.splitlines()[0])
    ap.add_argument("spec", help="task spec (TOML), e.g. design/specs/sevenbar_press.toml")
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args(argv)
    from .errors import DesignError, ProofFault
    from .run import design_machine

    try:
        d = design_machine(args.spec, Path(args.out))
    except ProofFault as exc:
        print(f"hmgen design-machine: {exc}", file=sys.stderr)
        return 3
    except DesignError as exc:
        print(f"hmgen design-machine: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"hmgen design-machine: cannot write the outputs: {exc}", file=sys.stderr)
        return 4
    r = d["results"]
    print(f"HM servo peak {r['servo_peak_torque']:.4g} N m ({r['ratio_peak']:.1%} of the direct drive's), energy "
          f"{r['servo_energy']:.4g} J ({r['ratio_energy']:.1%}); C loop: ripple {r['cv_ripple']:.3%}, within tolerance "
          f"{r['closed_loop']['within_tolerance']}; gate {'passed' if r['gate']['passed'] else 'FAILED'}; "
          f"wrote {Path(args.out) / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
