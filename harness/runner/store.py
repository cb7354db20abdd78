"""The results store: one SQLite file (``results.sqlite``) in the output directory.

One row per task, keyed by the hash of its configuration::

    tasks(hash PK, suite, kind, config JSON, status, error, owner, attempts,
          started, finished, time_s, metrics JSON)

``status`` is ``pending`` -> ``running`` -> ``ok`` | ``failed``.  A task is
claimed inside an ``IMMEDIATE`` transaction, so two runs into the same
directory never take the same task; a result is written in one transaction,
so a run killed with ``kill -9`` loses nothing it had finished.

A claim is a lease, not a pid: the claiming run's heartbeat (a thread with
its own connection, :meth:`Store.start_heartbeat`) renews ``lease`` (the
time it runs out) every :data:`HEARTBEAT_S`; a ``running`` row whose lease
has run out is taken again, whoever its owner was (another host, a pid now
reused).  An owner is ``host:pid:token``, unique to one :class:`Store`, so a
row of this host whose pid is dead, or is this very process under another
token (pids repeat after a container restart), is known to be orphaned and
taken at once.  WAL journal mode keeps readers (``report``) from blocking
writers.  Every database error (corrupted file, read-only, disk full) is a
:class:`StoreError`: one line for the command line; what was committed
stays.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import secrets
import socket
import sqlite3
import threading
import time

from core.errors import UsageError

#: how long a claim lasts without renewal (s), and how often the claiming run renews it
LEASE_S = 90.0
HEARTBEAT_S = 10.0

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
    metrics  TEXT,
    lease    REAL,
    code     TEXT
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
#: columns added since the first schema (an older store gets them on open)
ADDED = {"tasks": {"lease": "REAL", "code": "TEXT"}, "runs": {"code": "TEXT"}}


class StoreError(UsageError):
    """The results database cannot be read or written (one line on the command line)."""


def config_hash(config: dict) -> str:
    """Stable hash of a task configuration (sorted-key JSON, sha256, 16 hex)."""
    blob = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


#: the tokens of this process's open stores (an owner of this pid with another token is an orphan)
_LIVE_TOKENS: set[str] = set()


def owner_id() -> str:
    """``host:pid:token``: this process, and a token that tells two stores of one pid apart."""
    token = secrets.token_hex(4)
    _LIVE_TOKENS.add(token)
    return f"{socket.gethostname()}:{os.getpid()}:{token}"


def _known_orphan(owner: str | None, me: str) -> bool:
    """True when ``owner`` (another owner than ``me``) is certainly gone: a process of this host that no
    longer exists, or this process under another token.  Anything else waits for its lease to run out."""
    if not owner or owner == me:
        return not owner
    parts = owner.split(":")
    if len(parts) == 2:          # an owner of the first schema: host:pid
        parts.append("")
    host, pid = ":".join(parts[:-2]), parts[-2]
    if host != socket.gethostname():
        return False
    try:
        pid = int(pid)
    except ValueError:
        return False
    if pid == os.getpid():
        return parts[-1] not in _LIVE_TOKENS
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except (PermissionError, OverflowError):
        return False
    return False


def _guard(path, fn, *args):
    try:
        return fn(*args)
    except sqlite3.Error as e:
        raise StoreError(f"{path}: results database: {e}") from None


class Store:
    """Results of one output directory."""

    FILENAME = "results.sqlite"

    def __init__(self, out_dir):
        self.path = os.path.join(os.fspath(out_dir), self.FILENAME)
        self.db = None
        self._beat = None
        _guard(self.path, self._open)
        self.owner = owner_id()

    def _open(self):
        self.db = _connect(self.path)
        self.db.executescript(SCHEMA)
        for table, cols in ADDED.items():
            have = {r[1] for r in self.db.execute(f"PRAGMA table_info({table})")}
            for name, typ in cols.items():
                if name not in have:
                    self.db.execute(f"ALTER TABLE {table} ADD COLUMN {name} {typ}")

    def close(self):
        self.stop_heartbeat()
        _LIVE_TOKENS.discard(self.owner.rpartition(":")[2])
        if self.db is not None:
            self.db.close()

    # -- the lease ---------------------------------------------------------
    def start_heartbeat(self, every: float = HEARTBEAT_S):
        """Renew this store's claims every ``every`` seconds from a thread, until :meth:`close`."""
        if self._beat is not None:
            return
        stop = threading.Event()

        def beat():
            db = _connect(self.path)
            try:
                while not stop.wait(every):
                    try:
                        self.renew(db)
                    except sqlite3.Error:
                        pass   # a busy or full database: the next beat tries again
            finally:
                db.close()

        t = threading.Thread(target=beat, name="store-heartbeat", daemon=True)
        t.start()
        self._beat = (t, stop)

    def stop_heartbeat(self):
        if self._beat is not None:
            t, stop = self._beat
            stop.set()
            t.join(timeout=5)
            self._beat = None

    def renew(self, db=None):
        """Push the lease of every row this store holds :data:`LEASE_S` into the future."""
        db = db or self.db
        db.execute("UPDATE tasks SET lease=? WHERE status='running' AND owner=?", (time.time() + LEASE_S, self.owner))

    # -- writing -----------------------------------------------------------
    def add_tasks(self, suite: str, tasks: list[dict]) -> int:
        """Insert tasks not yet known; return how many were new."""
        return _guard(self.path, self._add_tasks, suite, tasks)

    def _add_tasks(self, suite, tasks):
        before = self.count()
        with self._tx():
            self.db.executemany(
                "INSERT OR IGNORE INTO tasks(hash, suite, kind, config, code) VALUES (?, ?, ?, ?, ?)",
                [(config_hash(t), suite, t["kind"], json.dumps(t, sort_keys=True), t.get("code")) for t in tasks])
        return self.count() - before

    def claim(self, hashes: list[str], retry_failed: bool = False) -> list[str]:
        """Atomically mark as ``running`` (by this store, with a fresh lease) those of ``hashes`` that are
        pending, failed (if ``retry_failed``) or orphaned (lease run out, or a known orphan); return them."""
        return _guard(self.path, self._claim, hashes, retry_failed)

    def _claim(self, hashes, retry_failed):
        got = []
        now = time.time()
        with self._tx():
            rows = self.db.execute(
                f"SELECT hash, status, owner, lease FROM tasks WHERE hash IN ({','.join('?' * len(hashes))})",
                hashes).fetchall() if hashes else []
            for h, status, owner, lease in rows:
                take = status == "pending" or (status == "failed" and retry_failed) or (
                    status == "running" and owner != self.owner
                    and (lease is None or lease < now or _known_orphan(owner, self.owner)))
                if take:
                    got.append(h)
            self.db.executemany(
                "UPDATE tasks SET status='running', owner=?, started=?, lease=?, attempts=attempts+1 WHERE hash=?",
                [(self.owner, now, now + LEASE_S, h) for h in got])
        return got

    def finish(self, h: str, metrics: dict | None, error: str | None, time_s: float):
        """Record a task's result (metrics made valid JSON: NaN -> null, +-inf -> +-1e308)."""
        status = "ok" if error is None else "failed"
        blob = json.dumps(finite(metrics), default=_jsonable, allow_nan=False) if metrics is not None else None

        def write():
            with self._tx():
                self.db.execute(
                    "UPDATE tasks SET status=?, error=?, metrics=?, finished=?, time_s=?, lease=NULL WHERE hash=?",
                    (status, error, blob, time.time(), time_s, h))
        _guard(self.path, write)

    def release(self, hashes):
        """Give back claimed tasks that were not run (e.g. on Ctrl-C)."""
        def write():
            with self._tx():
                self.db.executemany("UPDATE tasks SET status='pending', owner=NULL, lease=NULL WHERE hash=? AND "
                                    "status='running' AND owner=?", [(h, self.owner) for h in hashes])
        _guard(self.path, write)

    def log_run(self, run_id, suite, argv, finished=None, code=None):
        def write():
            with self._tx():
                self.db.execute("INSERT OR REPLACE INTO runs(id, suite, started, finished, argv, code) VALUES "
                                "(?, ?, COALESCE((SELECT started FROM runs WHERE id=?), ?), ?, ?, "
                                "COALESCE(?, (SELECT code FROM runs WHERE id=?)))",
                                (run_id, suite, run_id, time.time(), finished, json.dumps(argv), code, run_id))
        _guard(self.path, write)

    # -- reading -----------------------------------------------------------
    def count(self, status: str | None = None) -> int:
        if status is None:
            return _guard(self.path, lambda: self.db.execute("SELECT COUNT(*) FROM tasks").fetchone()[0])
        return _guard(self.path, lambda: self.db.execute("SELECT COUNT(*) FROM tasks WHERE status=?",
                                                         (status,)).fetchone()[0])

    def status_of(self, hashes) -> dict:
        """``{hash: status}`` of ``hashes``."""
        return {h: s for h, (s, _) in self.states(hashes).items()}

    def states(self, hashes) -> dict:
        """``{hash: (status, True when a running row's lease is live and not a known orphan)}``."""
        if not hashes:
            return {}
        now = time.time()

        def read():
            return self.db.execute(f"SELECT hash, status, owner, lease FROM tasks WHERE hash IN "
                                   f"({','.join('?' * len(hashes))})", list(hashes)).fetchall()
        return {h: (s, s == "running" and lease is not None and lease >= now and not _known_orphan(o, self.owner))
                for h, s, o, lease in _guard(self.path, read)}

    def suites(self) -> list[str]:
        """The suites whose tasks this store holds."""
        return [r[0] for r in _guard(self.path, lambda: self.db.execute(
            "SELECT DISTINCT suite FROM tasks ORDER BY suite").fetchall())]

    def last_code(self) -> str | None:
        """The code version of the latest run logged (None for a store of the first schema)."""
        row = _guard(self.path, lambda: self.db.execute(
            "SELECT code FROM runs WHERE code IS NOT NULL ORDER BY started DESC LIMIT 1").fetchone())
        return row[0] if row else None

    def records(self, suite: str | None = None) -> list[dict]:
        """All tasks as flat dicts: config keys (``code`` among them), status, error, time_s, metrics keys."""
        return _guard(self.path, self._records, suite)

    def _records(self, suite):
        q = "SELECT hash, suite, kind, config, status, error, time_s, metrics, attempts FROM tasks"
        args = ()
        if suite is not None:
            q += " WHERE suite=?"
            args = (suite,)
        out = []
        for h, s, kind, cfg, status, err, t, met, att in self.db.execute(q + " ORDER BY rowid", args):
            try:
                rec = {"hash": h, "suite": s, **json.loads(cfg), "status": status, "error": err,
                       "time_s": t, "attempts": att}
                if met:
                    rec.update(json.loads(met))
            except ValueError as e:
                raise StoreError(f"{self.path}: results database: row {h} does not decode: {e}") from None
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
        if et is None:
            try:
                self.db.execute("COMMIT")
                return False
            except sqlite3.Error:
                self._rollback()
                raise
        self._rollback()   # the error that ended the transaction is the one to tell
        return False

    def _rollback(self):
        if self.db.in_transaction:
            try:
                self.db.execute("ROLLBACK")
            except sqlite3.Error:
                pass


def _connect(path):
    db = sqlite3.connect(path, timeout=60.0, isolation_level=None)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA synchronous=NORMAL")
    return db


def finite(v):
    """``v`` with every non-finite float made JSON-valid: NaN -> None, +-inf -> +-1e308 (recursively;
    numpy scalars and arrays become Python values)."""
    if hasattr(v, "tolist") and type(v).__module__ == "numpy":
        v = v.tolist()
    if isinstance(v, float):
        if math.isnan(v):
            return None
        if math.isinf(v):
            return 1e308 if v > 0 else -1e308
        return v
    if isinstance(v, dict):
        return {k: finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite(x) for x in v]
    return v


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
