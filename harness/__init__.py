"""Fisheye correction measured against ground truth.

Importing this package points Dr.Jit at an LLVM >= 19 (see :mod:`harness.llvm`)
before anything can import mitsuba; without one it stops with one line naming
the Debian package to install, and exit code 2.
"""
import sys as _sys

from . import llvm as _llvm

try:
    LLVM_PATH = _llvm.configure()
except _llvm.LLVMNotFoundError as _e:  # pragma: no cover - exercised in a subprocess test
    print(f"error: {_e}", file=_sys.stderr)
    raise SystemExit(2)

__version__ = "0.1.0"
