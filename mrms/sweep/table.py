"""The sweep's CSV table: one row per run, appended and fsynced as runs finish.

Columns: ``point``, ``replica``, the swept keys, ``seed``,
``initial_seed``, ``status`` (``ok`` / ``diverged`` / ``error``),
``synchronized`` (the verdict of :func:`mrms.results.verdict.verdict`:
``true``/``false``, empty for an error), the metrics of
:meth:`mrms.Result.metrics`, with a network (:func:`mrms.sweep.sweep.has_network`) the
``net_*`` columns of :func:`mrms.results.network.network_columns` (what the run's
network did: messages per second, lost fraction, realized delays, ...), ``error`` (one line) and
``wall_time_s``. Floats are written with ``repr`` (they read back
bit-identical). Every row is one physical line, written with a single
``write`` then flushed and fsynced, so a process killed at any moment
leaves at most one incomplete last line; :meth:`SweepTable.open`
(``resume=True``) drops it, and any line that does not parse.

Beside the CSV, ``<name>.sweep.json`` records what the sweep is (the base
experiment, axes, seeds): ``--resume`` refuses to continue a table written
by a different sweep.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from mrms.errors import ConfigError
from mrms.results._atomic import atomic_write_text

__all__ = ["STATUSES", "SweepTable", "metric_names", "read_table", "sidecar_path"]

log = logging.getLogger(__name__)

#: Values of the ``status`` column.
STATUSES: tuple[str, ...] = ("ok", "diverged", "error")
_MAX_ERROR_CHARS = 600


def metric_names() -> tuple[str, ...]:
    """Keys of :meth:`mrms.Result.metrics`, in order (from a one-sample dummy result)."""
    import numpy as np

    from mrms.results.result import Result

    z = np.zeros
    dummy = Result(t=z(2), q=z((2, 2, 1)), dq=z((2, 2, 1)), tau=z((2, 2, 1)), e_p=z((2, 1, 1)),
                   e_v=z((2, 1, 1)), H=z((1, 1)), b=z(1), q_desired=z((2, 1)),
                   leader_acc=z((2, 1)), leader_acc_est=z((2, 1)), theta_f_norm=z((2, 1)),
                   theta_l_norm=z(2))
    return tuple(dummy.metrics())


def sidecar_path(path: str | Path) -> Path:
    """``results.csv`` -> ``results.csv.sweep.json``."""
    path = Path(path)
    return path.with_name(path.name + ".sweep.json")


def format_value(value: Any) -> str:
    """One CSV cell: repr for floats, ``true``/``false``, JSON for lists, one line."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        text = str(value)
    else:
        text = json.dumps(value, sort_keys=True)
    text = " | ".join(line.strip() for line in text.splitlines() if line.strip())
    return text if len(text) <= _MAX_ERROR_CHARS else text[: _MAX_ERROR_CHARS - 3] + "..."


def parse_cell(text: str) -> Any:
    """Inverse of :func:`format_value` for numbers (others stay strings)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _line(columns: Sequence[str], row: Mapping[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([format_value(row.get(c)) for c in columns])
    return buf.getvalue()


def _write_all(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Header plus rows, atomically."""
    header = _line(columns, {c: c for c in columns})
    atomic_write_text(path, header + "".join(_line(columns, r) for r in rows))


def read_table(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """(columns, complete rows as strings) of a sweep CSV; incomplete lines are dropped."""
    columns, rows, _ = _read(Path(path))
    return columns, rows


def _read(path: Path) -> tuple[list[str], list[dict[str, str]], int]:
    """Columns, good rows, and the number of lines dropped."""
    data = path.read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()  # text after the last newline: an incomplete line (or b"")
    dropped = 1 if tail.strip() else 0
    if not lines:
        return [], [], dropped
    try:
        columns = next(csv.reader([lines[0].decode("utf-8")]))
    except (UnicodeDecodeError, StopIteration, csv.Error):
        return [], [], dropped + len(lines)
    rows = []
    for raw in lines[1:]:
        try:
            fields = next(csv.reader([raw.decode("utf-8")]))
        except (UnicodeDecodeError, StopIteration, csv.Error):
            dropped += 1
            continue
        if len(fields) != len(columns):
            dropped += 1
            continue
        rows.append(dict(zip(columns, fields, strict=True)))
    return columns, rows, dropped


class SweepTable:
    """Append-only CSV of finished runs (see the module docstring).

    Use :meth:`open`; then :meth:`append` each finished row, and
    :meth:`finish` to rewrite the table sorted by point.
    """

    def __init__(self, path: Path, columns: Sequence[str], done: dict[int, dict[str, str]],
                 fh: IO[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.done = done
        self._fh = fh

    @classmethod
    def open(cls, path: str | Path, columns: Sequence[str], plan: Mapping[str, Any],
             n_runs: int, *, resume: bool = False, overwrite: bool = False) -> SweepTable:
        """Start a new table, or continue one with ``resume``.

        Args:
            path: The CSV file.
            columns: Its columns.
            plan: JSON description of the sweep, stored in the sidecar file
                and compared on resume.
            n_runs: Number of runs (valid ``point`` values are ``0..n_runs-1``).
            resume: Keep the finished rows of an existing table (after
                dropping incomplete lines) and append the rest.
            overwrite: Replace an existing table.

        Raises:
            ConfigError: The table exists and neither flag is given, or it was
                written by a different sweep.
        """
        from mrms.results._outputs import check_output_file

        path = Path(path)
        side = sidecar_path(path)
        for target in (path, side):  # regular files only (existence is handled below)
            check_output_file(target, overwrite=overwrite, exists_ok=True)
        plan_json = json.loads(json.dumps(plan))
        done: dict[int, dict[str, str]] = {}
        if path.exists() and resume:
            if side.is_file():
                try:
                    old_plan = json.loads(side.read_text(encoding="utf-8"))
                except (OSError, ValueError) as exc:
                    raise ConfigError(f"{side}: unreadable sweep description ({exc}); "
                                      "remove the table or drop --resume") from exc
                if old_plan != plan_json:
                    diff = sorted(k for k in set(old_plan) | set(plan_json)
                                  if old_plan.get(k) != plan_json.get(k))
                    raise ConfigError(
                        f"{path} was written by a different sweep (differs in {diff}); "
                        "use another --out, or --overwrite to start again")
            old_cols, rows, dropped = _read(path)
            if old_cols and old_cols != list(columns):
                raise ConfigError(f"{path}: columns {old_cols} differ from this sweep's "
                                  f"{list(columns)}; use another --out or --overwrite")
            for row in rows:
                try:
                    p = int(row["point"])
                except (KeyError, ValueError):
                    dropped += 1
                    continue
                if not 0 <= p < n_runs or p in done or row.get("status") not in STATUSES:
                    dropped += 1
                    continue
                done[p] = row
            if dropped:
                log.warning("%s: dropped %d incomplete or invalid line(s)", path, dropped)
            # rewrite without the bad lines, so appends start on a clean line
            _write_all(path, columns, done.values())
        elif path.exists() and not overwrite:
            raise ConfigError(f"{path} exists; pass --resume to continue that sweep or "
                              "--overwrite to start again")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            _write_all(path, columns, ())
        atomic_write_text(side, json.dumps(plan_json, indent=1, sort_keys=True) + "\n")
        fh = open(path, "a", encoding="utf-8", newline="")  # noqa: SIM115 - closed in finish
        return cls(path, columns, done, fh)

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one finished run, flushed and fsynced before returning."""
        self._fh.write(_line(self.columns, row))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.done[int(row["point"])] = {c: format_value(row.get(c)) for c in self.columns}

    def close(self) -> None:
        """Close the file (rows stay in finish order)."""
        if not self._fh.closed:
            self._fh.close()

    def finish(self) -> None:
        """Close and rewrite the table sorted by ``point`` (atomically)."""
        self.close()
        _write_all(self.path, self.columns, [self.done[p] for p in sorted(self.done)])
