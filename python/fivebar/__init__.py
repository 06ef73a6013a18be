"""fivebar: closed-loop simulation of the workspace's FMUs (FMI 2.0 and 3.0; co-simulation, and
Model Exchange for the plant and the motors) through fast ctypes calls, with the workspace's FMU
list (fmus.toml), option mapping, norms, figures and Dask runs. The API
(fivebar.fmu.FMU, fivebar.loop.ClosedLoop, fivebar.manifest) is described in docs/python.md."""

import os

# numpy's BLAS sums a dot product in an order that depends on its thread count, so an error norm
# (fivebar.metrics: a dot product) differs in the last bit between a Dask worker, which runs BLAS
# on one thread, and a process with more. One BLAS thread in every process that imports this
# package before numpy makes a run reproduce the documented numbers bit for bit; the loops
# themselves do no BLAS work.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
