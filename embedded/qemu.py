"""Run a bare-metal ELF on QEMU's Cortex-M4 board and collect its semihosting output."""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

BOARD = "mps2-an386"  # Cortex-M4F; memory at 0 and 0x20000000 (embedded/m4.ld)


@dataclass(frozen=True)
class Run:
    returncode: int  # the firmware's exit status (SYS_EXIT_EXTENDED), or QEMU's own failure
    output: str      # everything the firmware wrote by semihosting
    stderr: str      # QEMU's own messages


def run(elf: Path | str, *, icount: bool = False, timeout: float = 300.0, qemu: str = "qemu-system-arm") -> Run:
    """Run ``elf`` to completion.

    Parameters
    ----------
    elf : path
        Firmware linked with embedded/m4.ld and embedded/startup_m4.c.
    icount : bool
        ``-icount shift=0``: virtual time advances 1 ns per instruction, so
        the SysTick counts instructions (used by the measurement firmware).
    timeout : float
        Seconds before the run is killed (a hung firmware fails, not stalls).
    """
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "semihosting.txt"
        cmd = [qemu, "-M", BOARD, "-display", "none", "-monitor", "none", "-serial", "none",
               "-chardev", f"file,id=sh,path={out}",
               "-semihosting-config", "enable=on,target=native,chardev=sh", "-kernel", str(elf)]
        if icount:
            cmd[1:1] = ["-icount", "shift=0"]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        text = out.read_text() if out.exists() else ""
    return Run(r.returncode, text, r.stderr)


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("elf", type=Path)
    ap.add_argument("--icount", action="store_true")
    ap.add_argument("--out", type=Path, help="write the semihosting output here (default: stdout)")
    args = ap.parse_args(argv)
    r = run(args.elf, icount=args.icount)
    if args.out:
        args.out.write_text(r.output)
    else:
        sys.stdout.write(r.output)
    sys.stderr.write(r.stderr)
    if r.returncode != 0:
        print(f"qemu: {args.elf} exited with status {r.returncode}", file=sys.stderr)
    return r.returncode


if __name__ == "__main__":
    raise SystemExit(main())
