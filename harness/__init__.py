"""Fisheye correction measured against ground truth: the orchestration floor.

``harness.runner`` turns suites into tasks, runs them and stores the results;
``harness.cli`` is the command line (``python -m harness``), a thin layer over
the Python API of the floors below (see ``ARCHITECTURE.md``).  Importing this
package has no side effects: the LLVM set-up for Dr.Jit happens in
:func:`scenes.plugin.register`, the one door to Mitsuba.
"""
__version__ = "0.1.0"
