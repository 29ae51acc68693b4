"""Writing a run's outputs so that a fault never leaves a misleading folder.

Two layers:

- :func:`atomic_path` / :func:`write_text` / :func:`write_json`: one file
  appears whole or not at all, with the mode ``open()`` would give it (the
  umask applies; ``mkstemp``'s 0600 does not survive).
- :class:`StagedDir`: a whole run is written into a hidden sibling folder
  and renamed over ``--out`` only after its last file is written.  A write
  error (a full disk, a revoked permission) removes the partial folder and
  leaves ``--out`` as it was, so no half-written folder claims
  ``complete: true``.  :meth:`StagedDir.check` runs before any simulation:
  an unwritable destination costs nothing.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from hmgen.runtime.errors import OutputDirectoryError

#: A folder holding this file is a previous run: replacing it needs no --force.
RUN_MARKER = "metrics.json"


def current_umask() -> int:
    """The process umask, read without changing it where Linux allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def _plain_mode(path: Path, directory: bool = False) -> None:
    os.chmod(path, (0o777 if directory else 0o666) & ~current_umask())


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path next to ``path``; on success move it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        _plain_mode(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: str | Path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


class StagedDir:
    """A run's output folder, written aside and renamed into place whole.

    Parameters
    ----------
    out : path
        The destination (``--out``).
    force : bool
        Replace ``out`` even if it holds files that are not a previous run's.
    """

    def __init__(self, out: str | Path, force: bool = False):
        self.out = Path(out)
        self.force = force
        self.tmp: Path | None = None

    def check(self) -> Path:
        """Refuse an unusable destination and create the staging folder; return it.

        Raises
        ------
        OutputDirectoryError
            ``out`` is a file, is not empty and not a previous run (without
            ``force``), or its folder cannot be created or written.
        """
        out = self.out
        if out.exists() and not out.is_dir():
            raise OutputDirectoryError(f"--out {out}: exists and is not a folder")
        if out.is_dir():
            entries = [p.name for p in out.iterdir()]
            if entries and RUN_MARKER not in entries and not self.force:
                raise OutputDirectoryError(
                    f"--out {out}: not empty and not a previous run ({len(entries)} entries, no {RUN_MARKER}); "
                    "pass --force to replace it")
            if not os.access(out, os.W_OK | os.X_OK):
                raise OutputDirectoryError(f"--out {out}: folder is not writable")
        parent = out.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
            _plain_mode(self.tmp, directory=True)
            probe = self.tmp / ".probe"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            self.abort()
            raise OutputDirectoryError(f"--out {out}: cannot write in {parent}: {_why(exc)}") from None
        return self.tmp

    def commit(self) -> None:
        """Put the staged folder in place of ``out`` (the previous one, if any, is removed)."""
        assert self.tmp is not None, "check() first"
        old = None
        try:
            if self.out.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.old-", dir=self.tmp.parent))
                os.replace(self.out, old / "run")
            os.replace(self.tmp, self.out)
        except OSError as exc:
            if old is not None and (old / "run").exists() and not self.out.exists():
                os.replace(old / "run", self.out)
            self.abort()
            raise OutputDirectoryError(f"--out {self.out}: cannot put the new run in place: {_why(exc)}") from None
        finally:
            # Never delete the previous run unless something stands in its place.
            if old is not None and self.out.exists():
                shutil.rmtree(old, ignore_errors=True)
        self.tmp = None

    def abort(self) -> None:
        """Drop the staged folder; ``out`` keeps what it held."""
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
