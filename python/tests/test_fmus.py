"""Every FMU passes fmpy's validation with no problems and is loaded, initialised and stepped
by fmpy and by libcosim (libcosimpy)."""

import math

import numpy as np
import pytest

from conftest import require_fmus
from fivebar.fmu import ALL_FMUS, FMU, FMU_DIR


@pytest.mark.parametrize("name", ALL_FMUS)
def test_fmpy_validate_no_problems(name):
    require_fmus([name])
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(FMU_DIR / f"{name}.fmu"))
    assert problems == [], f"{name}: {problems}"


@pytest.mark.parametrize("name", ALL_FMUS)
def test_fmpy_loads_initialises_steps(name):
    require_fmus([name])
    f = FMU(name, "test")
    try:
        f.initialize({}, 0.0, 1.0)
        outs = [f.var(n).vr for n in f.outputs if f.var(n).type == "Real"]
        assert outs, f"{name} has no Real outputs"
        for k in range(10):
            f.slave.doStep(k * 0.0008, 0.0008)
        vals = f.slave.getReal(outs)
        assert all(math.isfinite(v) for v in vals)
    finally:
        f.free()


@pytest.mark.parametrize("name", ALL_FMUS)
def test_libcosim_loads_initialises_steps(name):
    require_fmus([name])
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=800_000)  # 0.8 ms in ns
    slave = CosimLocalSlave(fmu_path=str(FMU_DIR / f"{name}.fmu"), instance_name=name)
    idx = ex.add_local_slave(local_slave=slave)
    assert idx >= 0
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    variables = {v.name.decode(): v for v in ex.slave_variables(idx)}
    f = FMU(name, "md")  # only for the declared outputs
    try:
        outs = [n for n in f.outputs if f.var(n).type == "Real"]
    finally:
        f.free()
    assert set(outs) <= set(variables), set(outs) - set(variables)
    assert ex.step(25), f"libcosim could not step {name}"
    vals = obs.last_real_values(idx, [variables[n].reference for n in outs])
    assert np.all(np.isfinite(vals))
    assert ex.status().current_time == 25 * 800_000
