"""The bottom floor: lens zoo (:mod:`core.lens`), output views (:mod:`core.views`),
sphere geometry (:mod:`core.geometry`) and errors (:mod:`core.errors`).

Pure numpy/scipy: importing any of it loads neither Mitsuba, Dr.Jit nor OpenCV
and needs no LLVM (``tests/test_floors.py``).
"""
