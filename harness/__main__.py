import os

# one BLAS thread per process: the command's own processes (calibrate --jobs, run --jobs) use the cores, and
# OpenBLAS's threaded small products wait for a busy core on a loaded machine (docs/decisions.md, issue 22)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from harness.cli import main  # noqa: E402

raise SystemExit(main())
