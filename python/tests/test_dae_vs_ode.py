"""GGL DAE, index-1 DAE and reduced ODE give the same closed loop (short horizon)."""

import subprocess
import sys

from conftest import SCRIPTS, require_fmus


def test_dae_vs_ode_script_passes_on_a_short_horizon():
    require_fmus()
    r = subprocess.run([sys.executable, str(SCRIPTS / "dae_vs_ode.py"), "--duration", "1.0"],
                       capture_output=True, text=True, timeout=600)
    assert "GGL vs ODE" in r.stdout, r.stdout + r.stderr
    assert r.returncode == 0, r.stdout + r.stderr


def test_dae_vs_ode_differences_and_residuals():
    require_fmus()
    from fivebar.formulations import compare
    rep, runs = compare("ABS", "circle", 0.15, 0.1, 100.0, duration=1.0)
    assert rep["ggl_vs_ode_max"] <= 1e-6
    assert max(rep["max_abs_dq_rad"]["ggl-index1"].values()) <= 1e-6
    for f, v in rep["phi_norm_max"].items():
        assert v < 1e-6, f
    # the runs moved: a zero difference would also come from three identical copies of one run
    import numpy as np
    q1 = runs["ggl"].col("plant.q1")
    assert np.ptp(q1) > 1e-3
