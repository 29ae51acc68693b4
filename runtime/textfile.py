"""Reading the text inputs of the tools (scenario, parameter, sweep and
design TOML, measured CSV): one rule for all of them.

- Only a regular file is read (``/dev/zero``, a FIFO or a folder is refused
  before a byte is read), and at most :data:`MAX_BYTES` of it: a text input
  larger than that is not one of ours, and reading it whole could exhaust
  memory.
- The text is UTF-8; a leading byte-order mark (what some Windows editors
  and Excel's "CSV UTF-8" write) is accepted and dropped.  A binary or
  Latin-1 file is refused naming the first byte that is not UTF-8.

Every failure is raised as the caller's own :class:`~hmgen.runtime.errors.HmgenError`
subclass (``error``), with ``what`` ("scenario", "parameter file", ...) in
the message.  :func:`finite_number` is the one rule for a number in a parsed
table: a TOML int or float that is finite, never a bool.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path

from hmgen.runtime.errors import HmgenError

#: Largest text input read [bytes].  A scenario or parameter file is a few
#: kB and a measured CSV of 10^6 samples of a two-joint machine ~60 MB; 256 MB
#: leaves room and still fits in memory twice over.
MAX_BYTES = 256 * 1024 * 1024


def read_text(path: str | Path, what: str, error: type[HmgenError], max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of ``path`` (BOM dropped), or ``error`` naming the problem."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc.strerror}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a device, FIFO or socket)"
            raise error(f"{path}: cannot read {what}: it is {kind}")
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise error(f"{path}: cannot read {what}: {exc.strerror}") from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise error(f"{path}: {what} is larger than {max_bytes // (1024 * 1024)} MB, far more than any "
                    f"{what} of hmgen holds; refusing to read it")
    data = b"".join(chunks)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise error(f"{path}: {what} is not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} "
                    f"(line {line}); a binary file, or text saved as Latin-1 (save it as UTF-8)") from None


def read_toml(path: str | Path, what: str, error: type[HmgenError], max_bytes: int = MAX_BYTES) -> dict:
    """``path`` parsed as TOML (see :func:`read_text`), or ``error``."""
    text = read_text(path, what, error, max_bytes)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None


def finite_number(table: dict, key: str, label: str, error: type[HmgenError], default: float | None = None) -> float:
    """``table[key]`` as a float, or ``default`` when the key is absent.

    Parameters
    ----------
    table : dict
        A parsed TOML table.
    key : str
        The key read.
    label : str
        How a message names the key, e.g. ``"cv_motor.J"`` or
        ``"spec.toml: [task] rate"``; every message starts with it.
    error : type
        The caller's error class, raised on a missing key (without a
        ``default``) and on a value that is not a finite number.
    default : float, optional
        The value of an absent key (None: the key is required).
    """
    if key not in table:
        if default is None:
            raise error(f"{label}: missing")
        return float(default)
    v = table[key]
    # bool is an int to Python, but `J = true` is a typo, not 1 kg m^2
    ok = not isinstance(v, bool) and isinstance(v, (int, float))
    try:
        ok = ok and math.isfinite(v)
    except OverflowError:  # an int beyond a double (from Python; TOML's are 64-bit)
        ok = False
    if not ok:
        raise error(f"{label}: must be a finite number, got {v!r}")
    return float(v)
