"""The results store: one SQLite file (``results.sqlite``) in the output directory.

One row per task, keyed by the hash of its configuration::

    tasks(hash PK, suite, kind, config JSON, status, error, owner, attempts,
          started, finished, time_s, metrics JSON)

``status`` is ``pending`` -> ``running`` -> ``ok`` | ``failed``.  A task is
claimed inside an ``IMMEDIATE`` transaction, so two runs into the same
directory never take the same task; a result is written in one transaction,
so a run killed with ``kill -9`` loses nothing it had finished.  Rows left
``running`` by a process that no longer exists are taken again on resume.
WAL journal mode keeps readers (``report``) from blocking writers.
"""
from __future__ import annotations

import hashlib
import json
import os
import socket
import sqlite3
import time

SCHEMA = """
CREATE TABLE IF NOT EXISTS tasks (
    hash     TEXT PRIMARY KEY,
    suite    TEXT NOT NULL,
    kind     TEXT NOT NULL,
    config   TEXT NOT NULL,
    status   TEXT NOT NULL DEFAULT 'pending',
    error    TEXT,
    owner    TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    started  REAL,
    finished REAL,
    time_s   REAL,
    metrics  TEXT
);
CREATE INDEX IF NOT EXISTS tasks_status ON tasks(status);
CREATE TABLE IF NOT EXISTS runs (
    id       TEXT PRIMARY KEY,
    suite    TEXT,
    started  REAL,
    finished REAL,
    argv     TEXT
);
"""


def config_hash(config: dict) -> str:
    """Stable hash of a task configuration (sorted-key JSON, sha256, 16 hex)."""
    blob = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def owner_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _owner_alive(owner: str | None) -> bool:
    if not owner:
        return False
    host, _, pid = owner.rpartition(":")
    if host != socket.gethostname():
        return True  # cannot tell; assume a remote run is alive
    try:
        os.kill(int(pid), 0)
    except (ProcessLookupError, ValueError):
        return False
    except PermissionError:
        return True
    return True


class Store:
    """Results of one output directory."""

    FILENAME = "results.sqlite"

    def __init__(self, out_dir):
        self.path = os.path.join(os.fspath(out_dir), self.FILENAME)
        self.db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(SCHEMA)
        self.owner = owner_id()

    def close(self):
        self.db.close()

    # -- writing -----------------------------------------------------------
    def add_tasks(self, suite: str, tasks: list[dict]) -> int:
        """Insert tasks not yet known; return how many were new."""
        before = self.count()
        with self._tx():
            self.db.executemany(
                "INSERT OR IGNORE INTO tasks(hash, suite, kind, config) VALUES (?, ?, ?, ?)",
                [(config_hash(t), suite, t["kind"], json.dumps(t, sort_keys=True)) for t in tasks])
        return self.count() - before

    def claim(self, hashes: list[str], retry_failed: bool = False) -> list[str]:
        """Atomically mark as ``running`` (by this process) those of ``hashes``
        that are pending, failed (if ``retry_failed``) or orphaned; return them."""
        got = []
        with self._tx():
            rows = self.db.execute(
                f"SELECT hash, status, owner FROM tasks WHERE hash IN ({','.join('?' * len(hashes))})",
                hashes).fetchall() if hashes else []
            for h, status, owner in rows:
                take = status == "pending" or (status == "failed" and retry_failed) or (
                    status == "running" and owner != self.owner and not _owner_alive(owner))
                if take:
                    got.append(h)
            self.db.executemany(
                "UPDATE tasks SET status='running', owner=?, started=?, attempts=attempts+1 WHERE hash=?",
                [(self.owner, time.time(), h) for h in got])
        return got

    def finish(self, h: str, metrics: dict | None, error: str | None, time_s: float):
        status = "ok" if error is None else "failed"
        with self._tx():
            self.db.execute(
                "UPDATE tasks SET status=?, error=?, metrics=?, finished=?, time_s=? WHERE hash=?",
                (status, error, json.dumps(metrics, default=_jsonable) if metrics is not None else None,
                 time.time(), time_s, h))

    def release(self, hashes):
        """Give back claimed tasks that were not run (e.g. on Ctrl-C)."""
        with self._tx():
            self.db.executemany("UPDATE tasks SET status='pending', owner=NULL WHERE hash=? AND status='running' "
                                "AND owner=?", [(h, self.owner) for h in hashes])

    def log_run(self, run_id, suite, argv, finished=None):
        with self._tx():
            self.db.execute("INSERT OR REPLACE INTO runs(id, suite, started, finished, argv) VALUES "
                            "(?, ?, COALESCE((SELECT started FROM runs WHERE id=?), ?), ?, ?)",
                            (run_id, suite, run_id, time.time(), finished, json.dumps(argv)))

    # -- reading -----------------------------------------------------------
    def count(self, status: str | None = None) -> int:
        if status is None:
            return self.db.execute("SELECT COUNT(*) FROM tasks").fetchone()[0]
        return self.db.execute("SELECT COUNT(*) FROM tasks WHERE status=?", (status,)).fetchone()[0]

    def status_of(self, hashes) -> dict:
        if not hashes:
            return {}
        rows = self.db.execute(f"SELECT hash, status FROM tasks WHERE hash IN ({','.join('?' * len(hashes))})",
                               list(hashes)).fetchall()
        return dict(rows)

    def records(self, suite: str | None = None) -> list[dict]:
        """All tasks as flat dicts: config keys, status, error, time_s, metrics keys."""
        q = "SELECT hash, suite, kind, config, status, error, time_s, metrics, attempts FROM tasks"
        args = ()
        if suite is not None:
            q += " WHERE suite=?"
            args = (suite,)
        out = []
        for h, s, kind, cfg, status, err, t, met, att in self.db.execute(q + " ORDER BY rowid", args):
            rec = {"hash": h, "suite": s, **json.loads(cfg), "status": status, "error": err,
                   "time_s": t, "attempts": att}
            if met:
                rec.update(json.loads(met))
            out.append(rec)
        return out

    # -- helpers -----------------------------------------------------------
    def _tx(self):
        return _Tx(self.db)


class _Tx:
    def __init__(self, db):
        self.db = db

    def __enter__(self):
        for i in range(200):
            try:
                self.db.execute("BEGIN IMMEDIATE")
                return self.db
            except sqlite3.OperationalError as e:  # database is locked beyond the timeout
                if "locked" not in str(e) or i == 199:
                    raise
                time.sleep(0.05)

    def __exit__(self, et, ev, tb):
        self.db.execute("COMMIT" if et is None else "ROLLBACK")
        return False


def _jsonable(o):
    try:
        import numpy as np
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(o)
