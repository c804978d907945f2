"""The results table of a sweep: ``results.parquet`` and ``results.csv``, kept durable as jobs finish.

Every finished batch is appended at once to a journal (``.journal.jsonl``, one JSON
row per line, flushed to the OS), so a kill loses at most the batches in flight;
every few seconds and at the end :meth:`ResultsStore.flush` merges everything into
``results.parquet`` and ``results.csv`` (each written atomically, sorted by map,
objective, method and seed) and empties the journal.  Reading merges a leftover
journal (a line torn by a kill is skipped) and keeps one row per job: its latest
successful row, else its latest failure.  Appending a line costs well under a
millisecond, where writing a small Parquet file per batch cost tens (measured: it
made the client, not the workers, the bottleneck of 6x6 sweeps).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from mavsurv import atomic
from mavsurv.errors import InputError
from mavsurv.sweep.runner import COLUMNS

RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
JOURNAL = ".journal.jsonl"
KEY = ("map_sha256", "objective", "method", "seed")
_SORT = ("map", "map_sha256", "objective", "method", "seed")
_DTYPES = {"seed": "int64", "iterations": "int64", "optimal": "bool", "value": "float64",
           "reference": "float64", "gap": "float64", "wall_s": "float64", "peak_rss_mb": "float64"}


def check_out_dir(out: Path) -> None:
    """Create ``out`` if needed and check a file can be written there (before any work).

    Raises:
        InputError: ``out`` is a file, or cannot be created or written.
    """
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InputError(f"--out {out}: not writable ({exc.strerror or exc})") from None


def to_frame(rows: Iterable[dict[str, Any]]) -> Any:
    """A pandas DataFrame of result rows in :data:`COLUMNS` order, one row per job, sorted."""
    import pandas as pd

    df = pd.DataFrame(list(rows), columns=list(COLUMNS))
    if df.empty:
        return df.astype(_DTYPES)
    df["error"] = df["error"].fillna("").astype(str)
    df["_ok"] = df["error"] == ""
    df["_n"] = range(len(df))
    # one row per job: the latest success, else the latest failure
    df = df.sort_values(["_ok", "_n"]).drop_duplicates(list(KEY), keep="last")
    df = df.drop(columns=["_ok", "_n"]).astype(_DTYPES)
    return df.sort_values(list(_SORT), kind="stable").reset_index(drop=True)


class ResultsStore:
    """The results of one ``--out`` directory, written as jobs finish.

    Args:
        out: the directory.
        flush_every_s: :meth:`add` merges into results.parquet/csv at most this often (and never
            more often than 10 times the last merge took, so big tables are not rewritten constantly).
    """

    def __init__(self, out: Path, *, flush_every_s: float = 5.0) -> None:
        self.out = out
        self.flush_every_s = flush_every_s
        self._rows: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._flush_cost_s = 0.0
        self._journal: Any = None

    @property
    def parquet(self) -> Path:
        """The results.parquet path."""
        return self.out / RESULTS_PARQUET

    @property
    def journal(self) -> Path:
        """The journal of rows not merged yet."""
        return self.out / JOURNAL

    def has_results(self) -> bool:
        """Whether a previous sweep left results (merged or not) here."""
        return self.parquet.exists() or (self.journal.exists() and self.journal.stat().st_size > 0)

    def load(self) -> Any:
        """Read earlier results (results.parquet and a leftover journal) into the store; returns the frame.

        Raises:
            InputError: results.parquet exists but cannot be read.
        """
        import pandas as pd

        rows: list[dict[str, Any]] = []
        if self.parquet.exists():
            try:
                rows += pd.read_parquet(self.parquet).reindex(columns=list(COLUMNS)).to_dict("records")
            except Exception as exc:
                raise InputError(f"{self.parquet}: cannot be read ({type(exc).__name__}: {exc})") from None
        if self.journal.exists():
            with open(self.journal, encoding="utf-8") as fh:
                for line in fh:
                    try:
                        rows.append(json.loads(line))
                    except ValueError:  # the line a kill tore in half
                        continue
        self._rows = rows
        return to_frame(rows)

    def done_keys(self) -> set[tuple[str, str, str, int]]:
        """Keys (map hash, objective, method, seed) of the jobs that finished without error."""
        return {(r["map_sha256"], r["objective"], r["method"], int(r["seed"]))
                for r in self._rows if not r.get("error")}

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Keep ``rows`` durably (appended to the journal now); merge when it is time."""
        if not rows:
            return
        self._rows += rows
        if self._journal is None:
            self._journal = open(self.journal, "a", encoding="utf-8")  # noqa: SIM115 - kept open across batches
        self._journal.write("".join(json.dumps(_plain(r)) + "\n" for r in rows))
        self._journal.flush()
        wait = max(self.flush_every_s, 10 * self._flush_cost_s)
        if time.monotonic() - self._last_flush >= wait:
            self.flush()

    def frame(self) -> Any:
        """All rows, one per job, as a DataFrame."""
        return to_frame(self._rows)

    def flush(self) -> Any:
        """Write results.parquet and results.csv (atomically), then empty the journal; returns the frame."""
        t0 = time.monotonic()
        df = to_frame(self._rows)
        atomic.write_with(self.parquet, lambda tmp: df.to_parquet(tmp, index=False))
        atomic.write_with(self.out / RESULTS_CSV, lambda tmp: df.to_csv(tmp, index=False))
        if self._journal is not None:
            self._journal.close()
            self._journal = None
        if self.journal.exists():
            self.journal.unlink()
        self._rows = df.to_dict("records")
        self._last_flush = time.monotonic()
        self._flush_cost_s = self._last_flush - t0
        return df


def _plain(row: dict[str, Any]) -> dict[str, Any]:
    """A row with numpy scalars turned into Python ones (for JSON); NaN stays NaN."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        item = getattr(v, "item", None)
        out[k] = item() if callable(item) else v
        if isinstance(out[k], float) and math.isinf(out[k]):
            out[k] = math.nan
    return out
