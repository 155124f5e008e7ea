"""Atomic, resumable experiment files.

Every file is written to a temporary file in the same folder, flushed and
fsync'ed, then moved over the target with :func:`os.replace` (atomic on POSIX
and Windows), so an interrupted run leaves either the old or the new file,
never a truncated one.  :class:`ResultTable` rewrites ``results.csv`` after
every finished row, so rows are never lost; on a re-run it loads the rows that
exist and the runner skips their keys (resume).
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import signal
import threading

from ...base.interrupts import raise_pending

try:
    import fcntl
except ImportError:                # Windows
    fcntl = None


@contextlib.contextmanager
def interrupts_deferred():
    """Hold SIGINT and SIGTERM while the block runs (main thread only), so that a step
    that must not be cut in half -- write a file and record that it was written --
    completes; a signal that arrived meanwhile is then delivered to the handler that
    was in place (Ctrl-C raises KeyboardInterrupt after the block), as is one that
    Python could not deliver before (:mod:`tracer.base.interrupts`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if pending:
            signum = pending[0]
            handler = previous[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), signum)        # the default action, now that the block is done
        raise_pending()             # a Ctrl-C that Python could not deliver earlier (tracer.base.interrupts)


def atomic_write_bytes(path, data: bytes):
    """Write ``data`` to ``path`` atomically (``imageio.atomic_output``: a unique
    temporary file in the same folder, fsync, ``os.replace``, removed on any error)."""
    from ...base.imageio import atomic_output
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def atomic_write_text(path, text: str):
    atomic_write_bytes(path, text.encode("utf-8"))


def _json_clean(obj):
    # JSON has no NaN/Inf: write them as null so every reader can parse the file.
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):   # numpy scalars
        return _json_clean(obj.item())
    return obj


def write_json(path, obj):
    """Write ``obj`` as indented JSON atomically (NaN/Inf become null)."""
    atomic_write_text(path, json.dumps(_json_clean(obj), indent=2, sort_keys=False) + "\n")


def read_json(path):
    with open(path, "r", encoding="utf-8") as fh:
        return json.load(fh)


def _format(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    return str(v)


class ResultTable:
    """A CSV file of result rows, keyed by some columns, written atomically per row.

    Parameters
    ----------
    path : str
        The CSV file.
    columns : sequence of str
        Column order; every row must have all of them.
    key : sequence of str
        Columns that identify a row (e.g. sampler, randomize, spp, seed).
    types : dict, optional
        Column -> callable used to parse values read back (default float where
        possible, else str).
    defaults : dict, optional
        Column -> value for columns added after a file was written (a file of
        an older version lacking them is read with these values).
    """

    def __init__(self, path, columns, key, types=None, defaults=None):
        self.path = os.fspath(path)
        self.columns = list(columns)
        self.key = list(key)
        self.types = dict(types or {})
        self.defaults = dict(defaults or {})
        self.rows = []
        self._keys = set()
        if os.path.exists(self.path):
            self._load()

    def _parse(self, col, text):
        if col in self.types:
            return self.types[col](text)
        try:
            return float(text)
        except ValueError:
            return text

    def _load(self):
        with open(self.path, "r", encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            missing = [c for c in self.columns if c not in header and c not in self.defaults]
            if missing:
                raise ValueError(f"{self.path}: existing results file lacks column(s) {', '.join(missing)}; "
                                 "use another output folder")
            for raw in reader:
                row = {c: self._parse(c, raw[c]) if c in header else self.defaults[c] for c in self.columns}
                self.rows.append(row)
                self._keys.add(self.row_key(row))

    def row_key(self, row):
        return tuple(str(self._parse(c, _format(row[c]))) for c in self.key)

    def has(self, **key):
        return self.row_key(key) in self._keys

    def get(self, **key):
        k = self.row_key(key)
        for row in self.rows:
            if self.row_key(row) == k:
                return row
        return None

    def add(self, row):
        """Append ``row`` (a dict with every column) and rewrite the file atomically."""
        missing = [c for c in self.columns if c not in row]
        if missing:
            raise ValueError(f"result row lacks column(s) {', '.join(missing)}")
        row = {c: row[c] for c in self.columns}
        k = self.row_key(row)
        if k in self._keys:
            raise ValueError(f"duplicate result row {dict(zip(self.key, k))}")
        # File and memory change together: Ctrl-C/SIGTERM wait until both hold the row
        # (an interruption between the rename and the append left summary.json one row
        # short of results.csv), and a failed write leaves both without it.
        rows = self.rows + [row]
        with interrupts_deferred():
            self._write(rows)
            self.rows = rows
            self._keys.add(k)

    def flush(self):
        self._write(self.rows)

    def _write(self, rows):
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in rows:
            w.writerow([_format(row[c]) for c in self.columns])
        atomic_write_text(self.path, buf.getvalue())


LOCK_NAME = ".in-use.lock"
TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{6,}\.tmp$")     # imageio.atomic_output's temporaries


@contextlib.contextmanager
def folder_lock(folder, *, wait=False, what="study"):
    """Hold ``folder`` for this process while the block runs (an exclusive lock on
    ``folder/.in-use.lock``): a second run writing the same folder is refused with one
    line naming it, or, with ``wait``, waits until the first has finished.  Once held,
    temporaries that an earlier run of this program left behind when it was killed
    (``.<name>.XXXX.tmp``, :func:`tracer.base.imageio.atomic_output`) are removed: nobody
    else can be writing them.  Without ``fcntl`` (Windows) the folder is not locked."""
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, LOCK_NAME)
    fh = open(path, "a+", encoding="utf-8")
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "another process"
                raise ValueError(f"{folder} is in use by another {what} ({holder}); wait for it to finish "
                                 "(--wait) or use another -o folder") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}\n")
        fh.flush()
        remove_stale_temporaries(folder)
        yield
    finally:
        if fcntl is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def remove_stale_temporaries(folder):
    """Remove this program's temporaries (``.<name>.XXXX.tmp``) under ``folder``; return how many."""
    count = 0
    for root, _dirs, files in os.walk(folder):
        for name in files:
            if TEMPORARY.match(name):
                with contextlib.suppress(OSError):
                    os.unlink(os.path.join(root, name))
                    count += 1
    return count


def check_run_config(folder, config, *, name="run.json"):
    """Store ``config`` in ``folder/run.json`` or check that it matches the stored one.

    A resumed run must be the same experiment; differing fields raise a
    ValueError naming them.  Lists that only grow (samplers, sample counts,
    seeds) may differ: only the fields in ``config["fixed"]`` are compared.
    """
    path = os.path.join(folder, name)
    fixed = config.get("fixed", {})
    if os.path.exists(path):
        old = read_json(path)
        old_fixed = old.get("fixed", {})
        diff = sorted(k for k in set(fixed) | set(old_fixed) if _json_clean(fixed.get(k)) != old_fixed.get(k))
        if diff:
            detail = ", ".join(f"{k}: {old_fixed.get(k)!r} -> {_json_clean(fixed.get(k))!r}" for k in diff)
            raise ValueError(f"{folder} holds results of a different experiment ({detail}); "
                             "use another -o folder or --overwrite")
    write_json(path, config)
