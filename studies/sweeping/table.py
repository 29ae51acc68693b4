"""The sweep's one table: rows appended as they come, resumable, sorted at the end.

In ``--out``:

``sweep.json``           the sweep's identity (hash of every run's inputs),
                         written first; a different sweep is refused there;
``results.partial.csv``  rows in completion order, flushed per chunk; what an
                         interrupted sweep resumes from (a torn last line is
                         dropped and its run made again);
``results.csv``          every row in run order, once all are done (floats as
                         the shortest text that reads back to the same double,
                         so the bytes do not depend on the workers);
``results.parquet``      the same, where pyarrow is installed;
``timing.json``          wall times (the only output that differs between
                         two runs of the same sweep).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from hmgen.runtime.errors import HmgenError

PARTIAL, FINAL, IDENTITY = "results.partial.csv", "results.csv", "sweep.json"


class SweepOutputError(HmgenError, OSError):
    """--out cannot take this sweep (another sweep's results, or unwritable)."""


def cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class Table:
    def __init__(self, out: Path, columns: list[str], identity: str, source: str, force: bool = False):
        self.out, self.columns = Path(out), list(columns)
        self.identity = identity
        if self.out.exists() and not self.out.is_dir():
            raise SweepOutputError(f"--out {out}: is not a folder")
        if (self.out.is_dir() and not (self.out / IDENTITY).exists() and any(self.out.iterdir())
                and not force):
            raise SweepOutputError(f"--out {out}: holds files that are not a sweep's (no {IDENTITY}); give an "
                                   "empty or new folder, or --force to write into it")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepOutputError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
        ident = self.out / IDENTITY
        if ident.exists():
            try:
                held = json.loads(ident.read_text(encoding="utf-8")).get("identity")
            except (OSError, ValueError):
                held = None
            if held != identity:
                raise SweepOutputError(f"--out {out}: holds the results of a different sweep ({ident}); "
                                       "give another --out or remove that folder")
        else:
            (self.out / IDENTITY).write_text(json.dumps({"identity": identity, "sweep": source}, indent=1) + "\n",
                                             encoding="utf-8")
        self._fh = None

    # -------------------------------------------------------------- resume
    def done_rows(self) -> dict[int, dict]:
        """Rows already made (run index -> row as text), from the final or the partial table."""
        rows: dict[int, dict] = {}
        for name in (FINAL, PARTIAL):
            p = self.out / name
            if not p.exists():
                continue
            with open(p, newline="", encoding="utf-8") as fh:
                text = fh.read()
            lines = text.splitlines(keepends=True)
            if lines and not lines[-1].endswith("\n"):
                lines = lines[:-1]  # torn by the interruption: that run is made again
            reader = csv.reader(lines)
            header = next(reader, None)
            if header != self.columns:
                continue
            for rec in reader:
                if len(rec) != len(self.columns):
                    continue
                row = dict(zip(self.columns, rec))
                try:
                    rows[int(row["run"])] = row
                except ValueError:
                    continue
        return rows

    # -------------------------------------------------------------- append
    def append(self, rows: list[dict]):
        p = self.out / PARTIAL
        if self._fh is None:
            if p.exists():
                _drop_torn_line(p)
            new = not p.exists() or p.stat().st_size == 0
            self._fh = open(p, "a", newline="", encoding="utf-8")
            if new:
                self._fh.write(",".join(self.columns) + "\n")
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        for r in rows:
            w.writerow([cell(r.get(c)) for c in self.columns])
        self._fh.write(buf.getvalue())
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self):
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    # -------------------------------------------------------------- finish
    def finish(self, rows: dict[int, dict]) -> list[Path]:
        """Write results.csv (and .parquet) in run order; drop the partial table.

        ``rows``: run index -> row as text (:func:`cell` of every value).
        """
        self.close()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for k in sorted(rows):
            w.writerow([rows[k][c] for c in self.columns])
        final = self.out / FINAL
        tmp = final.with_suffix(".csv.tmp")
        tmp.write_text(buf.getvalue(), encoding="utf-8")
        os.replace(tmp, final)
        written = [final]
        pq = write_parquet(final)
        if pq:
            written.append(pq)
        (self.out / PARTIAL).unlink(missing_ok=True)
        return written


def _drop_torn_line(path: Path) -> None:
    """Cut a last line that the interruption left without its newline.

    Cut, not ended: a row torn inside its last number can have every column
    and would read back as a wrong value.
    """
    with open(path, "r+b") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def write_parquet(csv_path: Path) -> Path | None:
    """results.parquet next to ``csv_path`` if pyarrow is installed, else None."""
    try:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq
    except ImportError:
        return None
    # Every column as text first so an all-empty column does not become null-typed,
    # then numbers where every non-empty cell is one.
    table = pacsv.read_csv(csv_path, convert_options=pacsv.ConvertOptions(
        strings_can_be_null=True, quoted_strings_can_be_null=False))
    out = csv_path.with_suffix(".parquet")
    tmp = out.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out)
    return out
