"""fivebar: closed-loop co-simulation of FMI 2.0 FMUs through fast ctypes calls, with the
workspace's FMU list (fmus.toml), option mapping, norms, figures and Dask runs. The API
(fivebar.fmu.FMU, fivebar.loop.ClosedLoop, fivebar.manifest) is described in docs/python.md."""
