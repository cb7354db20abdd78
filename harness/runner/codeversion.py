"""The version of the code that computes a task: package version + a hash of its sources.

A task's result depends on the code as much as on its configuration, so the
task memos (:func:`harness.runner.tasks._disk_cache`) and the store's rows
(:func:`harness.runner.store.config_hash` of the configuration with its
``code``) are keyed by :func:`code_version`: a change to any source that
computes results (uncommitted edits included) makes new rows and new memos,
and never mixes with what older code produced.  The git commit, when there
is one, is only shown (:func:`describe`): the source hash is what keys.

The parent process computes it once and hands it to its workers in
``HARNESS_CODE_VERSION`` so that every process of a run agrees.
"""
from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: the folders whose files compute a task's result (the command line and the reports do not)
SOURCE_DIRS = ("core", "scenes", "solvers", "correction", "metrics", os.path.join("harness", "runner"))
SOURCE_EXT = (".py", ".toml", ".xml", ".json")
ENV = "HARNESS_CODE_VERSION"


def package_version() -> str:
    """The version in pyproject.toml (the installed distribution's when the file is absent)."""
    try:
        with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
            return str(tomllib.load(fh)["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        from importlib import metadata
        try:
            return metadata.version("fisheye-harness")
        except metadata.PackageNotFoundError:
            return "0"


def source_hash(root: str = ROOT) -> str:
    """sha256 (12 hex) over the relative paths and bytes of every source file under :data:`SOURCE_DIRS`."""
    h = hashlib.sha256()
    for d in SOURCE_DIRS:
        base = os.path.join(root, d)
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames[:] = sorted(n for n in dirnames if n != "__pycache__" and not n.startswith("."))
            for name in sorted(filenames):
                if not name.endswith(SOURCE_EXT):
                    continue
                p = os.path.join(dirpath, name)
                h.update(os.path.relpath(p, root).replace(os.sep, "/").encode() + b"\0")
                with open(p, "rb") as fh:
                    h.update(fh.read())
                h.update(b"\0")
    return h.hexdigest()[:12]


@functools.lru_cache(maxsize=1)
def _computed() -> str:
    return f"{package_version()}+src.{source_hash()}"


def code_version() -> str:
    """``<package version>+src.<source hash>``: ``$HARNESS_CODE_VERSION`` when the parent set it."""
    return os.environ.get(ENV) or _computed()


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The checkout's commit (12 hex, ``+dirty`` with uncommitted changes), or None without git."""
    try:
        head = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short=12", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", *SOURCE_DIRS],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def describe() -> str:
    """The code version with the git commit it was taken from, for the runs table and the report."""
    g = git_commit()
    return f"{code_version()} (git {g})" if g else code_version()
