"""Render cache: one folder per hash of everything that determines a render.

The root is ``$HARNESS_RENDER_CACHE``, else ``$XDG_CACHE_HOME/fisheye-harness/render``
(``~/.cache/...``).  An entry is written into a temporary sibling folder and
renamed into place (atomic on one file system), so a reader never sees a
half-written entry and two processes rendering the same key both end with one
complete entry.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from importlib.metadata import version as _version

import numpy as np


def cache_root(cache_dir=None) -> str:
    if cache_dir is not None:
        return os.fspath(cache_dir)
    env = os.environ.get("HARNESS_RENDER_CACHE")
    if env:
        return env
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "fisheye-harness", "render")


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON-able: {type(o).__name__}")


def key_of(obj) -> str:
    """SHA-256 (hex, first 32 digits) of the canonical JSON of ``obj`` plus library versions."""
    full = {"obj": obj, "mitsuba": _version("mitsuba"), "drjit": _version("drjit")}
    s = json.dumps(full, sort_keys=True, separators=(",", ":"), default=_default)
    return hashlib.sha256(s.encode()).hexdigest()[:32]


def lookup(key, required, cache_dir=None):
    """The entry folder of ``key`` if it exists with all ``required`` files, else None."""
    d = os.path.join(cache_root(cache_dir), key)
    if os.path.isdir(d) and all(os.path.isfile(os.path.join(d, f)) for f in required):
        return d
    return None


def store(key, produce, cache_dir=None) -> str:
    """Run ``produce(tmp_folder)`` and move the folder into the cache atomically.

    An advisory lock per key (``fcntl.flock`` on ``.KEY.lock``) makes a second
    process that wants the same entry wait for the first instead of rendering
    it again; it then finds the finished entry.
    """
    import fcntl

    root = cache_root(cache_dir)
    os.makedirs(root, exist_ok=True)
    final = os.path.join(root, key)
    lock_path = os.path.join(root, f".{key}.lock")
    with open(lock_path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if os.path.isdir(final):
                return final
            return _store_locked(key, produce, root, final)
        finally:
            # a waiter holding the old file finds the entry; at worst a late
            # process renders once more, and the rename keeps the entry whole
            try:
                os.unlink(lock_path)
            except OSError:
                pass
            fcntl.flock(lock, fcntl.LOCK_UN)


def _store_locked(key, produce, root, final):
    tmp = tempfile.mkdtemp(prefix=f".{key}.", dir=root)
    try:
        produce(tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if not os.path.isdir(final):   # not a lost race: a real error
                raise
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def atomic_copy(src, dst):
    """Copy a file so that ``dst`` appears complete or not at all."""
    tmp = f"{dst}.tmp{os.getpid()}"
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def scratch_dir() -> str:
    return tempfile.mkdtemp(prefix="harness-render-")
