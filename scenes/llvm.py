"""Find an LLVM shared library that Dr.Jit 1.5 can use (version >= 19).

Dr.Jit locates LLVM through ``DRJIT_LIBLLVM_PATH``, then ``libLLVM.so``, then
the highest-versioned ``libLLVM*.so.*`` it sees.  LLVM 15 and 16 load but abort
the process (exit 134, ``Cannot select: fmaximum``) on the first kernel, so the
harness must point Dr.Jit at LLVM >= 19 *before* mitsuba or drjit is imported.

This file is pure standard library so that it can also run as a script before
any virtual environment exists::

    python3 scenes/llvm.py --check     # print the library found, exit 2 if none
    python3 scenes/llvm.py --ensure    # as root: apt-get install libllvm19 if none
"""
from __future__ import annotations

import glob
import os
import re
import sys

MIN_VERSION = 19
DEBIAN_PACKAGE = "libllvm19"
INSTALL_HINT = f"apt-get update && apt-get install -y {DEBIAN_PACKAGE}"

#: Directories searched, in order.  ``HARNESS_LLVM_SEARCH_PATH`` (``:``-separated)
#: replaces them (used by the tests to simulate a machine without LLVM).
DEFAULT_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib/llvm-*/lib",
    "/usr/lib64",
    "/usr/lib",
    "/usr/local/lib",
)

_VERSION_RE = re.compile(r"libLLVM(?:-|\.so\.)(\d+)")


class LLVMNotFoundError(RuntimeError):
    """No LLVM >= 19 shared library could be found."""


def library_version(path: str) -> int | None:
    """Major LLVM version encoded in a library file name, or None.

    >>> library_version("/usr/lib/x86_64-linux-gnu/libLLVM-19.so.1")
    19
    >>> library_version("/usr/lib/libLLVM.so.20.1")
    20
    """
    m = _VERSION_RE.search(os.path.basename(path))
    return int(m.group(1)) if m else None


def search_dirs() -> list[str]:
    env = os.environ.get("HARNESS_LLVM_SEARCH_PATH")
    patterns = env.split(":") if env is not None else list(DEFAULT_DIRS)
    dirs: list[str] = []
    for pat in patterns:
        for d in sorted(glob.glob(pat)):
            if os.path.isdir(d) and d not in dirs:
                dirs.append(d)
    return dirs


def candidates(dirs: list[str] | None = None) -> list[tuple[int, str]]:
    """All ``(version, path)`` of LLVM shared libraries found, newest first."""
    found: dict[str, tuple[int, str]] = {}
    for d in search_dirs() if dirs is None else dirs:
        for path in glob.glob(os.path.join(d, "libLLVM*.so*")):
            v = library_version(path)
            if v is None or not os.path.isfile(path):
                continue
            real = os.path.realpath(path)
            # keep one name per real file, preferring the shortest name
            if real not in found or len(path) < len(found[real][1]):
                found[real] = (v, path)
    return sorted(found.values(), key=lambda vp: (-vp[0], len(vp[1])))


def find_llvm(dirs: list[str] | None = None) -> str | None:
    """Path of the newest LLVM >= 19 library, or None."""
    for version, path in candidates(dirs):
        if version >= MIN_VERSION:
            return path
    return None


def configure() -> str:
    """Point Dr.Jit at a usable LLVM; return the library path.

    A ``DRJIT_LIBLLVM_PATH`` already set to an existing LLVM >= 19 is kept.
    Raises :class:`LLVMNotFoundError` (one-line message) if there is none.
    """
    preset = os.environ.get("DRJIT_LIBLLVM_PATH")
    if preset and os.path.isfile(preset) and (library_version(preset) or 0) >= MIN_VERSION:
        return preset
    path = find_llvm()
    if path is None:
        have = ", ".join(f"{v}" for v, _ in candidates()) or "none"
        raise LLVMNotFoundError(
            f"no LLVM >= {MIN_VERSION} found for Dr.Jit (found: {have}); "
            f"install the Debian package {DEBIAN_PACKAGE}: {INSTALL_HINT}"
        )
    os.environ["DRJIT_LIBLLVM_PATH"] = path
    return path


def _main(argv: list[str]) -> int:
    mode = argv[1] if len(argv) > 1 else "--check"
    if mode not in ("--check", "--ensure"):
        print("usage: llvm.py [--check|--ensure]", file=sys.stderr)
        return 2
    path = find_llvm()
    if path:
        print(f"LLVM for Dr.Jit: {path}")
        return 0
    if mode == "--ensure" and hasattr(os, "geteuid") and os.geteuid() == 0:
        print(f"no LLVM >= {MIN_VERSION}; installing {DEBIAN_PACKAGE} ...", file=sys.stderr)
        rc = os.system(f"apt-get update -qq && DEBIAN_FRONTEND=noninteractive "
                       f"apt-get install -y -qq {DEBIAN_PACKAGE} >/dev/null")
        path = find_llvm()
        if rc == 0 and path:
            print(f"LLVM for Dr.Jit: {path}")
            return 0
    print(f"error: no LLVM >= {MIN_VERSION} for Dr.Jit; run as root: {INSTALL_HINT}",
          file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(_main(sys.argv))
