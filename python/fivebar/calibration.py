"""Identification of the virtual robot's unmodelled physics against the thesis's measured tables.

A handful of global parameters (drive-train friction and play per joint, the encoder noise, the
controller's computation delay) is fitted to the measured error norms of one table and then used,
unchanged, to predict the others. The model is the FMU closed loop of fivebar.loop (controller ->
DCMotors -> ParallelRobot at 0.8 ms, the chapter-5 virtual experiment of docs/results_fmu.md);
every evaluation is a batch of independent runs on fivebar.dist.run_cases (Dask or serial).

Fit: residuals r_i = ln(ours_i / thesis_i) of the per-joint norms of the fit table (a relative
error, symmetric in over- and under-prediction), parameters in log space inside bounds, scipy's
least_squares (trust-region reflective) with a forward-difference Jacobian whose columns are run as
one parallel batch, started from the best points of a seeded Sobol screening at every admissible
delay. The computation delay is an integer number of samples: it is screened and then profiled (every
admissible value at the continuous optimum) instead of being differentiated. Intervals: from the Jacobian at the optimum (s^2 (J^T J)^-1 with
s^2 the residual variance), and a linearised bootstrap over the table's cells (cells resampled with
replacement, one Gauss-Newton step from the optimum per resample).

Every run of a calibration uses the same noise seed (common random numbers), so the objective is a
deterministic function of the parameters and the twin preset with that seed reproduces every cell.
"""

from __future__ import annotations

import contextlib
import math
import statistics as st
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np

from . import cases as C
from .thesis_tables import TABLES


# -- the parameters -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Param:
    """One fitted parameter: its FMU variable, unit, fit bounds, the range a data sheet or textbook
    makes plausible (with the source), and the documented start value."""
    key: str
    role: str
    var: str
    unit: str
    lo: float
    hi: float
    plausible: tuple
    start: float
    source: str

    @property
    def arg(self) -> str:
        return f"{self.role}.{self.var}"


# Link-side values: the motor's (5.2) constants are G = 99, Kt = Ke = 0.02282, R = 0.64 Ohm.
_SRC_COULOMB = ("small DC gearmotor with a 99:1 planetary gear: a no-load current of 0.1-0.3 A gives "
                "G Kt I0 = 0.2-0.7 N.m at the link; the thesis's own backlash compensation voltages of section "
                "5.1 (0.05-0.65 V) correspond to G Kt V / R = 0.18-2.3 N.m")
_SRC_VISCOUS = ("gearmotor data-sheet class: motor viscous damping 1e-6-1e-5 N.m.s/rad times G^2 = 9801, plus "
                "gear churning losses; the back-EMF damping G^2 Kt Ke / R = 8.0 N.m.s/rad of (5.2) is already "
                "in the model")
_SRC_PLAY = ("backlash of planetary gearheads on gearmotor data sheets: 0.3-3 deg (precision to low-cost classes), "
             "at most 3 deg = 0.052 rad")
_SRC_DAMPING = ("tooth-contact damping of a gear mesh: damping ratio 0.01-0.15 of the contact mode, "
                "2 zeta sqrt(k J_m) = 0.1-2 N.m.s/rad with the plant's gear_stiffness 1000 N.m/rad and motor_inertia "
                "0.05 kg.m2; in this loop it also stands in for the motor's electrical damping G^2 Kt Ke / R = 8.0 "
                "N.m.s/rad, which DCMotors applies at the link rate it is wired to, not at the motor side")
_SRC_NOISE = ("an incremental optical encoder has no analogue noise; electrical and mechanical jitter of "
              "at most about one count of the 99 000 counts per revolution, 2 pi / 99 000 = 6.3e-5 rad")

# The drive train of the ParallelRobot FMU (friction and play at each actuated joint), when the
# FMU declares it; the motor-side friction terms of DCMotors otherwise.
PLANT_PARAMS = [
    Param("coulomb1", "plant", "friction_coulomb1", "N.m", 1e-2, 10.0, (0.03, 2.5), 0.2, _SRC_COULOMB),
    Param("coulomb2", "plant", "friction_coulomb2", "N.m", 1e-2, 10.0, (0.03, 2.5), 0.2, _SRC_COULOMB),
    Param("viscous1", "plant", "friction_viscous1", "N.m.s/rad", 1e-3, 20.0, (0.0, 0.5), 0.05, _SRC_VISCOUS),
    Param("viscous2", "plant", "friction_viscous2", "N.m.s/rad", 1e-3, 20.0, (0.0, 0.5), 0.05, _SRC_VISCOUS),
    Param("play1", "plant", "backlash1", "rad", 1e-5, 0.05, (0.0, 0.052), 0.001, _SRC_PLAY),
    Param("play2", "plant", "backlash2", "rad", 1e-5, 0.05, (0.0, 0.052), 0.001, _SRC_PLAY),
    Param("damping", "plant", "gear_damping", "N.m.s/rad", 1.0, 200.0, (0.1, 2.0), 20.0, _SRC_DAMPING),
]
MOTOR_PARAMS = [
    Param("coulomb1", "motor", "Fc1", "N.m", 1e-2, 10.0, (0.03, 2.5), 0.2, _SRC_COULOMB),
    Param("coulomb2", "motor", "Fc2", "N.m", 1e-2, 10.0, (0.03, 2.5), 0.2, _SRC_COULOMB),
    Param("viscous1", "motor", "b1", "N.m.s/rad", 1e-3, 20.0, (0.0, 0.5), 0.05, _SRC_VISCOUS),
    Param("viscous2", "motor", "b2", "N.m.s/rad", 1e-3, 20.0, (0.0, 0.5), 0.05, _SRC_VISCOUS),
]
NOISE = Param("noise", "controller", "encoder_noise", "rad", 1e-6, 1e-2, (0.0, 6.3e-5), 2e-5, _SRC_NOISE)
# The period the controller's code assumes in the velocity filter (5.1) and the update law, against
# the real loop period of 0.8 ms (docs/mechanisms.md: the one candidate that makes the error
# proportional to the joint rate with plausible values). Ts / Ts_code scales the velocity estimate;
# the norms see |1 - Ts/Ts_code|, so a loop slower than the code assumes (Ts_code < 0.8 ms here) and
# one faster (Ts_code > 0.8 ms) are two branches, fitted as two candidates.
_SRC_CLOCK = ("the DAQ loop of a Pentium III PC with two PCI DAQ boards under a general-purpose OS: between a "
              "free-running loop (a few register accesses per channel, about 0.3 ms) and one paced by a 1 ms OS "
              "timer tick (1-2 ms), against the 0.8 ms of section 5.1; section 6.2 names the DAQ as what limits "
              "the sampling period: a real period 0.4-2.5 times the assumed one, Ts_code = 0.32-2.0 ms on the "
              "0.8 ms loop")
CLOCK_SLOW = Param("clock_slow", "controller", "Ts_code", "s", 3.2e-4, 8e-4, (3.2e-4, 8e-4), 5.2e-4,
                   _SRC_CLOCK + "; this branch: the real loop slower than assumed (Ts/Ts_code 1-2.5)")
CLOCK_FAST = Param("clock_fast", "controller", "Ts_code", "s", 8e-4, 2e-3, (8e-4, 2e-3), 1.2e-3,
                   _SRC_CLOCK + "; this branch: the real loop faster than assumed (Ts/Ts_code 0.4-1)")
ALL_PARAMS = {p.key + "@plant": p for p in PLANT_PARAMS}
ALL_PARAMS.update({p.key + "@motor": p for p in MOTOR_PARAMS})
ALL_PARAMS["noise"] = NOISE
ALL_PARAMS["clock_slow"] = CLOCK_SLOW
ALL_PARAMS["clock_fast"] = CLOCK_FAST

DELAY_VAR = "computation_delay"
DELAYS = (0, 1, 2, 3, 4)     # samples of 0.8 ms: 0-3.2 ms of computation time
DELAY_START = 1              # the FMUs' default (docs/control.md section 8a)
DELAY_PLAUSIBLE = (1, 4)     # the thesis's adaptive laws need computation time: at least one sample
SRC_DELAY = ("the thesis: the adaptive laws 'need much more time to calculate'; the FMUs' default is one "
             "sample (0.8 ms), the controller's data path allows 0..10")


def default_param_set(plant_fmu) -> list[Param]:
    """The drive train of the plant FMU when it declares friction and play, else the motor's friction."""
    if plant_fmu.has("friction_coulomb1") and plant_fmu.has("backlash1"):
        # Coulomb friction and play per joint and the noise (viscous friction on request); the contact
        # damping too when the loop reads the link side (without motor_angle outputs the loop with
        # play needs a contact damping far above a gear's to be stable: docs/calibration.md)
        keys = ["coulomb1@plant", "coulomb2@plant", "play1@plant", "play2@plant"]
        if not plant_fmu.has("motor_angle1"):
            keys.append("damping@plant")
        return [ALL_PARAMS[k] for k in keys] + [NOISE]
    if plant_fmu.has("friction_coulomb1"):
        return PLANT_PARAMS[:4] + [NOISE]
    return MOTOR_PARAMS + [NOISE]


def plausible_bounds(p: Param) -> Param:
    """p with its fit bounds narrowed to the plausible range (a zero lower end keeps p.lo: ln 0)."""
    from dataclasses import replace
    return replace(p, lo=max(p.lo, p.plausible[0]), hi=min(p.hi, p.plausible[1]))


def param_of(fitted: dict) -> Param:
    """The Param of a fitted parameter of a calibration JSON (its key, role and FMU variable)."""
    for p in ALL_PARAMS.values():
        if (p.key, p.role, p.var) == (fitted["key"], fitted["role"], fitted["var"]):
            return p
    raise KeyError(f"no parameter {fitted['key']} ({fitted['role']}.{fitted['var']}) in ALL_PARAMS")


def params_by_keys(keys: list[str]) -> list[Param]:
    out = []
    for k in keys:
        if k not in ALL_PARAMS:
            raise SystemExit(f"--params: unknown parameter '{k}' (known: {', '.join(ALL_PARAMS)})")
        out.append(ALL_PARAMS[k])
    return out


# -- the cells ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Cell:
    """One run of the closed loop and the thesis's values it is compared with."""
    id: str
    table: str          # the per-joint table: 5-1, 5-3, 5-5, 5-7, 5-9
    row: str            # the thesis's row key ("0.15/100", "Line/0", "Downward/100")
    law: str
    task: str
    radius: float | None = None
    frequency: float | None = None
    load: int = 0

    def measured(self) -> list[float]:
        """The thesis's values compared with this run: (q1, q2) norms, or for the set point
        (q1 D, q2 D) of the row's movement."""
        i = C.LAWS.index(self.law)
        row = TABLES[self.table][self.row]
        return [row[i], row[4 + i]]


CIRCLE_TABLE = {0.05: "5-3", 0.1: "5-5", 0.2: "5-7"}
HELD_OUT = ("5-1", "5-3", "5-7", "5-9")
FIT_TABLE = "5-5"


def table_cells(table: str, laws=C.LAWS, radii=C.RADII, loads=C.LOADS) -> list[Cell]:
    """The runs behind one of the thesis's per-joint tables (rows the thesis lacks are skipped)."""
    out = []
    if table in ("5-3", "5-5", "5-7"):
        f = {v: k for k, v in CIRCLE_TABLE.items()}[table]
        for law in laws:
            for r in radii:
                for load in loads:
                    row = f"{r:g}/{load}"
                    if row in TABLES[table]:
                        out.append(Cell(f"{table}/{law}/{row}", table, row, law, "circle", r, f, load))
    elif table == "5-9":
        for law in laws:
            for task in ("line", "square"):
                for load in (0, 100):
                    row = f"{task.capitalize()}/{load}"
                    out.append(Cell(f"5-9/{law}/{row}", "5-9", row, law, task, None, None, load))
    elif table == "5-1":
        # one set-point run gives both rows (Downward and Upward) of its load
        for law in laws:
            for load in (0, 100):
                for mv in ("Downward", "Upward"):
                    out.append(Cell(f"5-1/{law}/{mv}/{load}", "5-1", f"{mv}/{load}", law, "setpoint", None, None, load))
    else:
        raise ValueError(f"no cells for table {table}")
    return out


def run_id(cell: Cell) -> str:
    """Cells sharing one simulation (the set point's two movements) share the run id."""
    if cell.task == "setpoint":
        return f"5-1/{cell.law}/setpoint/{cell.load}"
    return cell.id


def noise_seed(seed: int) -> int:
    """The noise seed of every run of a calibration with `seed`: one noise sequence for all runs and
    evaluations (common random numbers), so that the twin preset with this seed reproduces every
    cell."""
    return int(seed) % 2_147_483_647


def case_for(cell: Cell, values: dict, delay: int, seed: int, formulation: str, base_param=()) -> dict:
    """The case dictionary (fivebar.cases) of a cell with the parameter values {Param: value}."""
    param = list(base_param) + [f"{p.arg}={v!r}" for p, v in values.items()]
    param += [f"controller.{DELAY_VAR}={int(delay)}", f"controller.noise_seed={noise_seed(seed)}"]
    if cell.task == "setpoint":
        return C.case(run_id(cell), cell.law, "setpoint", load=cell.load,
                      settings=dict(C.SET_POINT_EXP, switch_time=C.SWITCH), duration=2 * C.SWITCH,
                      formulation=formulation, param=param, kind="setpoint")
    return C.case(run_id(cell), cell.law, cell.task, cell.radius, cell.frequency, cell.load,
                  settings=C.TRACKING_EXP, formulation=formulation, param=param)


def values_of(cell: Cell, result: dict) -> list[float] | None:
    """Our values of a cell from its run's result (None when the run failed)."""
    if "error" in result:
        return None
    if cell.task == "setpoint":
        mv = "D" if cell.row.startswith("Downward") else "U"
        return [abs(x) for x in result["steady"][mv]]
    n = result["norms"]
    return [n["norm_q1_deg"], n["norm_q2_deg"]]


# -- the model evaluations ------------------------------------------------------------------------

class Progress:
    """One progress line for a whole calibration, on stderr (tqdm): runs done of the runs planned,
    how many came from the run cache, the current phase, the best cost so far and an ETA.

    The plan is an upper bound per phase (the optimizer may stop before its budget); when a phase
    ends its plan becomes what it ran, so the total shrinks towards the truth. The ETA is the
    planned runs left times the wall time per computed run so far (cache hits cost nothing, so it
    is pessimistic while a resumed calibration is still reading its cache)."""

    def __init__(self, enabled: bool = True, desc: str = "calibration"):
        self.enabled, self.desc = enabled, desc
        self.bar = None
        self.plan: dict[str, int] = {}
        self.ran: dict[str, int] = {}
        self.phase_name = "setup"
        self.done = self.hits = 0
        self.best = None
        self.t0 = time.perf_counter()

    @contextlib.contextmanager
    def phase(self, name: str, planned: int | None = None):
        """Runs inside count to phase `name`; planned: its planned runs (an upper bound; replaces
        what expect() planned for it)."""
        prev = self.phase_name
        self.phase_name = name
        if planned is not None:
            self.plan[name] = int(planned)
        self._show()
        try:
            yield
        finally:
            self.plan[name] = self.ran.get(name, 0)
            self.phase_name = prev
            self._show()

    def expect(self, **planned):
        """Plans later phases: expect(predictions=36, baseline=36)."""
        for k, v in planned.items():
            self.plan[k.replace("_", " ")] = int(v)
        self._show()

    def tick(self, _i=None, _result=None, hit=False):
        """fivebar.dist.run_cases' on_result: one run done."""
        self.done += 1
        self.hits += bool(hit)
        self.ran[self.phase_name] = self.ran.get(self.phase_name, 0) + 1
        self._show()

    def cost(self, c: float):
        if self.best is None or c < self.best:
            self.best = float(c)

    def total(self) -> int:
        names = set(self.plan) | set(self.ran)
        return sum(max(self.plan.get(n, 0), self.ran.get(n, 0)) for n in names)

    def eta_s(self) -> float | None:
        computed = self.done - self.hits
        if computed <= 0:
            return None
        return max(self.total() - self.done, 0) * (time.perf_counter() - self.t0) / computed

    def text(self) -> str:
        eta = self.eta_s()
        parts = [self.phase_name, f"{self.hits} from the cache"]
        if self.best is not None:
            parts.append(f"best cost {self.best:.4g}")
        parts.append("ETA " + ("?" if eta is None else f"{eta / 60:.1f} min" if eta >= 60 else f"{eta:.0f} s"))
        return ", ".join(parts)

    def _show(self):
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm
            self.bar = tqdm(total=self.total(), desc=self.desc, unit="run", file=sys.stderr, mininterval=0.5,
                            bar_format="{desc}: {n}/{total} runs |{bar:24}| {elapsed} elapsed{postfix}")
        self.bar.total = max(self.total(), self.done)
        self.bar.set_postfix_str(self.text(), refresh=False)
        self.bar.n = self.done
        self.bar.refresh() if self.bar.n == self.bar.total else self.bar.update(0)

    def write(self, *args):
        """print() that keeps the bar intact (the log of a calibration goes to stdout)."""
        text = " ".join(str(a) for a in args)
        if self.bar is not None:
            from tqdm import tqdm
            tqdm.write(text, file=sys.stdout)
        else:
            print(text, flush=True)

    def close(self):
        if self.bar is not None:
            self._show()
            self.bar.close()
            self.bar = None


class Evaluator:
    """Runs batches of (cells, parameter values, delay) through fivebar.dist.run_cases and keeps
    count of runs, simulated seconds and wall time."""

    def __init__(self, params: list[Param], formulation="ode", seed=0, serial=False, client=None,
                 progress=True, log=print, fixed=(), cache=None, ggl_where_ode_stops=False, engine="fmu"):
        """fixed: "role.variable=value" items set in every run (parameters held, not fitted).
        progress: a Progress shared by the calibration's evaluators, or a bool (a Progress of
        this evaluator's own, or none). cache: a fivebar.runcache.RunCache (None: every run is
        computed). ggl_where_ode_stops: a run the reduced ODE stops near the singular set is run
        again with the GGL DAE, in every batch (the fit too), instead of counting as failed
        (FAILED_RESIDUAL) there; predictions() does this for its cells in any case."""
        self.params, self.formulation, self.seed, self.fixed = params, formulation, seed, list(fixed)
        self.serial, self.client, self.log, self.cache = serial, client, log, cache
        self.ggl_where_ode_stops = ggl_where_ode_stops
        # "native" (fivebar.native: the FMU loop's signals bit for bit, in Rust) or "fmu"
        self.engine = engine
        self.last_ggl: list[set] = []   # per job of the last batch: the cells the GGL DAE computed
        self.progress = progress if isinstance(progress, Progress) else Progress(bool(progress))
        self.runs = 0
        self.computed = 0
        self.sim_s = 0.0
        self.wall_s = 0.0
        self.failures = []

    def values(self, x_log: np.ndarray) -> dict:
        return {p: float(math.exp(v)) for p, v in zip(self.params, x_log)}

    def batch(self, jobs: list[tuple[list[Cell], dict, int]], desc="runs", formulation: str | None = None) -> list[dict]:
        """jobs: [(cells, {Param: value}, delay)] -> per job {cell id: [our values] or None}, in the
        evaluator's plant formulation or `formulation`."""
        cases, index = [], []
        for j, (cells, vals, delay) in enumerate(jobs):
            seen = {}
            for c in cells:
                rid = run_id(c)
                if rid not in seen:
                    seen[rid] = len(cases)
                    cases.append(dict(case_for(c, vals, delay, self.seed, formulation or self.formulation, self.fixed),
                                      id=f"{j}:{rid}"))
                index.append((j, c, seen[rid]))
        results = self.run(cases, desc)
        ggl = set()
        if self.ggl_where_ode_stops and (formulation or self.formulation) != "ggl":
            redo = [k for k, r in enumerate(results) if "error" in r and "reduced ODE stopped" in r["error"]]
            if redo:
                again = self.run([dict(cases[k], formulation="ggl") for k in redo], desc + " (GGL DAE)")
                for k, r in zip(redo, again):
                    results[k] = r
                ggl = set(redo)
        out = [dict() for _ in jobs]
        self.last_ggl = [set() for _ in jobs]
        for j, c, k in index:
            v = values_of(c, results[k])
            if v is None:
                self.failures.append(f"{c.id} ({results[k]['error'][:300]})")
            elif k in ggl:
                self.last_ggl[j].add(c.id)
            out[j][c.id] = v
        return out

    def run(self, cases: list[dict], desc="runs", count=True) -> list[dict]:
        """Results of fivebar.dist.run_cases for case dicts, through the evaluator's cache, shown in
        its progress and (count) counted in its runs, simulated and wall time."""
        from .dist import run_cases
        t0 = time.perf_counter()
        cases = [dict(c, engine=self.engine) for c in cases]
        results, info = run_cases(cases, serial=self.serial, progress=False, desc=desc, client=self.client,
                                  cache=self.cache, on_result=self.progress.tick)
        if count:
            self.wall_s += time.perf_counter() - t0
            self.runs += len(cases)
            self.computed += info["cache"]["misses"]
            self.sim_s += sum(r["duration"] for r in results)
        return results


# A failed run (the robot driven into a singularity by an unstable parameter set) is a residual of
# this size per value: ln(20), twenty times off, larger than any residual of a run that works.
FAILED_RESIDUAL = math.log(20.0)


def thesis_values(cells: list[Cell]) -> dict:
    """{cell id: the thesis's values} (the "measured" values of a fit against the thesis)."""
    return {c.id: c.measured() for c in cells}


def synthetic_values(ev: Evaluator, cells: list[Cell], truth: dict, delay: int, scatter: float, seed: int) -> dict:
    """"Measured" values of a robot with known parameters: the model's own with `truth` and `delay`
    (its noise realisation is ev's seed, another one than the fit's), each value multiplied by
    exp(N(0, scatter^2)) (the trial-to-trial scatter of an experiment; seeded)."""
    out = ev.batch([(cells, truth, delay)], desc="synthetic tables")[0]
    bad = [k for k, v in out.items() if v is None]
    if bad:
        raise ValueError(f"synthetic tables: the runs of {bad[:3]} failed with the true parameters: {ev.failures[:2]}")
    rng = np.random.default_rng(seed)
    return {c.id: [float(x * math.exp(scatter * rng.standard_normal())) for x in out[c.id]] for c in cells}


def residuals(cells: list[Cell], ours: dict, meas: dict) -> np.ndarray:
    r = []
    for c in cells:
        v = ours.get(c.id)
        for k, m in enumerate(meas[c.id]):
            r.append(FAILED_RESIDUAL if v is None or not (v[k] > 0) else math.log(v[k] / m))
    return np.array(r)


class Objective:
    """The residual vector of the fit cells as a function of x = ln(parameters), at a fixed delay,
    with a cache (least_squares asks for f and J at the same points).

    The Jacobian is a forward-difference one (all columns as one parallel batch) at the start and
    then every `refresh`-th request; in between it is Broyden's rank-one update of the previous one
    along the step just taken (J += (df - J dx) dx^T / dx^T dx), which costs no run. The intervals
    use a fresh forward-difference Jacobian (Objective.fd_jac)."""

    def __init__(self, ev: Evaluator, cells: list[Cell], meas: dict, delay: int, fd_step=0.05, log=print,
                 refresh=3):
        self.ev, self.cells, self.meas, self.delay, self.h, self.log = ev, cells, meas, delay, fd_step, log
        self.refresh = refresh
        self._last = None   # (x, f, J, requests since the last full Jacobian)
        self.cache: dict[tuple, np.ndarray] = {}
        self.history: list[dict] = []
        self.lo = np.array([math.log(p.lo) for p in ev.params])
        self.hi = np.array([math.log(p.hi) for p in ev.params])

    def _key(self, x):
        return tuple(np.round(np.asarray(x, dtype=float), 12))

    def many(self, xs: list[np.ndarray], desc="evaluations") -> list[np.ndarray]:
        todo = [x for x in xs if self._key(x) not in self.cache]
        uniq = {self._key(x): x for x in todo}
        if uniq:
            outs = self.ev.batch([(self.cells, self.ev.values(x), self.delay) for x in uniq.values()], desc=desc)
            for (k, x), o in zip(uniq.items(), outs):
                r = residuals(self.cells, o, self.meas)
                self.cache[k] = r
                self.history.append({"x": [float(v) for v in x], "delay": self.delay, "cost": float(0.5 * r @ r)})
        return [self.cache[self._key(x)] for x in xs]

    def fun(self, x):
        r = self.many([x], desc="f")[0]
        self.ev.progress.cost(0.5 * r @ r)
        self.log(f"[calibrate]   d = {self.delay}, cost {0.5 * r @ r:.4f}, rms log error {np.sqrt(np.mean(r * r)):.4f}: "
                 + ", ".join(f"{p.key} {math.exp(v):.4g}" for p, v in zip(self.ev.params, x)))
        return r

    def steps(self, x):
        """Forward steps of h in each log parameter, backward where the upper bound is near."""
        out = []
        for i in range(len(x)):
            h = self.h if x[i] + self.h <= self.hi[i] else -self.h
            xi = np.array(x, dtype=float)
            xi[i] += h
            out.append((xi, h))
        return out

    def fd_jac(self, x):
        f0 = self.many([x])[0]
        st_ = self.steps(x)
        fs = self.many([xi for xi, _ in st_], desc="J")
        return np.column_stack([(f - f0) / h for f, (_, h) in zip(fs, st_)])

    def jac(self, x):
        x = np.asarray(x, dtype=float)
        f = self.many([x])[0]
        if self._last is not None and self._last[3] + 1 < self.refresh:
            x0, f0, J0, n = self._last
            dx = x - x0
            if dx @ dx > 0:
                J = J0 + np.outer(f - f0 - J0 @ dx, dx) / (dx @ dx)
                self._last = (x, f, J, n + 1)
                return J
        J = self.fd_jac(x)
        self._last = (x, f, J, 0)
        return J


def covariance(J: np.ndarray, r: np.ndarray, n_params: int):
    """s^2 (J^T J)^-1 with s^2 = |r|^2 / (m - n); the pseudo-inverse with the directions the data
    do not determine (singular values below 1e-8 of the largest) left out. Returns (cov, s^2,
    singular values, number of such directions, a mask of the parameters that have a share of at
    least NULL_SHARE in one of them: their variance is unbounded, which the pseudo-inverse hides)."""
    m = len(r)
    s2 = float(r @ r) / max(m - n_params, 1)
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    keep = sv > 1e-8 * sv.max() if sv.size and sv.max() > 0 else np.zeros_like(sv, dtype=bool)
    inv = (Vt[keep].T / sv[keep] ** 2) @ Vt[keep]
    # the null directions: those of the dropped singular values and, when J has fewer rows than
    # columns, the ones the SVD does not return
    null = np.ones(J.shape[1], dtype=bool) if not keep.any() else None
    if null is None:
        P = np.eye(J.shape[1]) - Vt[keep].T @ Vt[keep]     # projector on the null space
        null = np.sqrt(np.clip(np.diag(P), 0.0, None)) >= NULL_SHARE
    return s2 * inv, s2, [float(s) for s in sv], int(J.shape[1] - keep.sum()), null


# A parameter whose unit vector has at least this share (the norm of its projection) in the null
# space of the Jacobian is not determined by the data.
NULL_SHARE = 1e-3
Z95 = 1.959964


def log_interval(lo_log: float, hi_log: float, box: tuple[float, float]) -> tuple[list, bool]:
    """A 95 % interval [lo_log, hi_log] of ln p as ([lo, hi] in p, identified). A parameter is
    identified when the interval is finite and narrower (in ln p) than the fit bounds `box` (in p):
    otherwise the data determine it less than its bounds do, and the interval is reported unbounded,
    [0.0, None] (p > 0: ln p from -inf to +inf). Every exp is of a value within the fit box's
    width of ln p, so it cannot overflow."""
    width = math.log(box[1]) - math.log(box[0])
    if not (math.isfinite(lo_log) and math.isfinite(hi_log)) or hi_log - lo_log > width:
        return [0.0, None], False
    return [math.exp(lo_log), math.exp(hi_log)], True


def linearised_bootstrap(J: np.ndarray, r: np.ndarray, rows_per_cell: int, n_boot: int, seed: int):
    """Parameter deviations dx of the resamples: cells drawn with replacement, one Gauss-Newton step
    dx = -lstsq(J_b, r_b) from the optimum each, less the step of the full data."""
    rng = np.random.default_rng(seed)
    ncell = len(r) // rows_per_cell
    # the full data's own step (not 0 when the optimizer stopped on its budget or at a bound) is
    # subtracted: the resamples measure the spread, not the distance to a better optimum
    full, *_ = np.linalg.lstsq(J, r, rcond=None)
    out = []
    for _ in range(n_boot):
        pick = rng.integers(0, ncell, ncell)
        rows = (pick[:, None] * rows_per_cell + np.arange(rows_per_cell)).ravel()
        dx, *_ = np.linalg.lstsq(J[rows], r[rows], rcond=None)
        out.append(full - dx)
    return np.array(out)


@contextlib.contextmanager
def local_client(workers: int, scheduler: str | None = None):
    """One Dask client for all evaluations of a calibration: a LocalCluster of `workers`
    processes, or an existing scheduler."""
    import logging
    from dask.distributed import Client, LocalCluster
    if scheduler:
        from .dist import _package_zip
        client = Client(scheduler)
        client.upload_file(_package_zip())
        try:
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.CRITICAL)
    client = Client(cluster)
    try:
        yield client
    finally:
        for name in list(logging.root.manager.loggerDict):
            if name.startswith("distributed"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
        client.close()
        cluster.close()


def fit(ev: Evaluator, cells: list[Cell], meas: dict, *, n_screen=8, n_starts=2, max_nfev=12, delays=DELAYS,
        fd_step=0.05, n_boot=400, log=print) -> dict:
    """The calibration: Sobol screening at every delay, least_squares from the best n_starts
    (point, delay) pairs, the delay profile at the optimum (and a refit at the best delay when it differs),
    intervals. Returns a JSON-able dict."""
    from scipy.optimize import least_squares
    from scipy.stats import qmc

    t0 = time.perf_counter()
    params = ev.params
    n = len(params)
    # the documented start point and a seeded Sobol sample of the log box, at every admissible delay
    # (the delay changes the norms more than any continuous parameter: it is screened, not only profiled)
    objs = {int(d): Objective(ev, cells, meas, int(d), fd_step, log) for d in delays}
    obj = objs.get(DELAY_START) or next(iter(objs.values()))
    x_doc = np.log([p.start for p in params])
    sob = qmc.Sobol(n, scramble=True, seed=ev.seed).random(max(n_screen, 1))
    xs = [x_doc] + [obj.lo + u * (obj.hi - obj.lo) for u in sob[:n_screen]]
    log(f"[calibrate] screening {len(xs)} points at delays {list(objs)} ({len(xs) * len(objs) * len(cells)} values)")
    points = [(x, d) for d in objs for x in xs]
    # the plan of the progress display: every phase's runs (upper bounds for the optimizer's)
    R = len({run_id(c) for c in cells})
    budget = R * (max_nfev + -(-max_nfev // 3) * n)    # f evaluations + a fresh Jacobian every 3rd J
    pr = ev.progress
    pr.expect(optimizer=min(n_starts, len(points)) * budget, delay_profile=len(delays) * R, intervals=(n + 1) * R)
    with pr.phase("screening", len(points) * R):
        costs = [float(0.5 * r @ r) for d in objs for r in objs[d].many(xs, desc=f"screening d = {d}")]
    for c in costs:
        pr.cost(c)
    order = list(np.argsort(costs))
    screening = [{"x": [float(v) for v in x], "delay": int(d), "cost": c} for (x, d), c in zip(points, costs)]
    runs = []
    for k, i in enumerate(order[:n_starts]):
        x0, d0 = points[i]
        log(f"[calibrate] start {k + 1}/{n_starts} at delay {d0} (screening cost {costs[i]:.4f})")
        o = objs[d0]
        with pr.phase("optimizer"):
            res = least_squares(o.fun, x0, jac=o.jac, bounds=(o.lo, o.hi), method="trf", x_scale=1.0,
                                max_nfev=max_nfev, xtol=1e-3, ftol=1e-4, gtol=1e-6)
        # the budget of the starts not yet run stays planned
        pr.plan["optimizer"] = pr.ran.get("optimizer", 0) + (min(n_starts, len(points)) - k - 1) * budget
        runs.append({"start": [float(v) for v in x0], "x": [float(v) for v in res.x], "cost": float(res.cost),
                     "nfev": int(res.nfev), "njev": int(res.njev or 0), "status": int(res.status),
                     "message": str(res.message), "delay": int(d0)})
        log(f"[calibrate]   -> cost {res.cost:.4f} after {res.nfev} f / {res.njev} J evaluations ({res.message})")
    best = min(runs, key=lambda r: r["cost"])
    x_best, d_best = np.array(best["x"]), best["delay"]
    obj = objs[d_best]
    # the delay profile at the continuous optimum
    log(f"[calibrate] delay profile d = {list(delays)} at the optimum")
    with pr.phase("delay profile"):
        prof_out = ev.batch([(cells, ev.values(x_best), d) for d in delays], desc="delay profile")
    profile = {int(d): float(0.5 * np.sum(residuals(cells, o, meas) ** 2)) for d, o in zip(delays, prof_out)}
    for v in profile.values():
        pr.cost(v)
    d_min = min(profile, key=profile.get)
    if d_min != d_best and profile[d_min] < best["cost"] - 1e-9:
        log(f"[calibrate] delay {d_min} fits better ({profile[d_min]:.4f} < {best['cost']:.4f}): refit there")
        obj2 = Objective(ev, cells, meas, d_min, fd_step, log)
        nf = max(3, max_nfev // 2)
        with pr.phase("refit", R * (nf + -(-nf // 3) * n)):
            res = least_squares(obj2.fun, x_best, jac=obj2.jac, bounds=(obj2.lo, obj2.hi), method="trf",
                                x_scale=1.0, max_nfev=nf, xtol=1e-3, ftol=1e-4, gtol=1e-6)
        runs.append({"start": [float(v) for v in x_best], "x": [float(v) for v in res.x], "cost": float(res.cost),
                     "nfev": int(res.nfev), "njev": int(res.njev or 0), "status": int(res.status),
                     "message": str(res.message), "delay": d_min})
        if res.cost < best["cost"]:
            best, x_best, d_best, obj = runs[-1], np.array(res.x), d_min, obj2
    # intervals at the optimum
    with pr.phase("intervals"):
        r = obj.many([x_best])[0]
        J = obj.fd_jac(x_best)
    cov, s2, sv, n_null, null = covariance(J, r, n)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    sd[null] = np.inf
    boot = linearised_bootstrap(J, r, 2, n_boot, ev.seed)
    z = Z95
    fitted = []
    for i, p in enumerate(params):
        b = x_best[i] + boot[:, i]
        at_bound = bool(x_best[i] <= obj.lo[i] + 1e-3 or x_best[i] >= obj.hi[i] - 1e-3)
        ci_j, ok_j = log_interval(x_best[i] - z * sd[i], x_best[i] + z * sd[i], (p.lo, p.hi))
        ci_b, ok_b = log_interval(float(np.percentile(b, 2.5)), float(np.percentile(b, 97.5)), (p.lo, p.hi))
        if null[i]:
            # the linearised bootstrap's least-squares steps have no component along a null
            # direction (minimum norm): their spread says nothing about it
            ci_b, ok_b = [0.0, None], False
        fitted.append({
            "key": p.key, "role": p.role, "var": p.var, "unit": p.unit, "value": float(math.exp(x_best[i])),
            "ci_jacobian": ci_j, "identified_jacobian": ok_j,
            "sd_log": float(sd[i]) if math.isfinite(sd[i]) else None,
            "ci_bootstrap": ci_b, "identified_bootstrap": ok_b,
            "bounds": [p.lo, p.hi], "plausible": list(p.plausible), "start": p.start, "source": p.source,
            "at_bound": at_bound,
            "plausible_ok": bool(p.plausible[0] <= math.exp(x_best[i]) <= p.plausible[1]),
        })
    # delay "interval": the delays whose profile cost is within the chi-square(1) 95 % threshold
    thr = profile[d_best] + 0.5 * 3.841 * s2
    return {
        "params": fitted,
        "delay": {"value": int(d_best), "profile": {str(k): v for k, v in profile.items()},
                  "ci": [int(d) for d in sorted(profile) if profile[d] <= thr], "source": SRC_DELAY},
        "cost": float(0.5 * r @ r), "rms_log_error": float(np.sqrt(np.mean(r * r))), "s2": s2,
        "n_residuals": int(len(r)), "n_params": n + 1, "singular_values": sv, "n_unidentified": n_null,
        "screening": screening, "starts": runs, "x_log": [float(v) for v in x_best],
        "history": obj.history if obj is not None else [],
        "fit_wall_s": time.perf_counter() - t0,
    }


# -- predictions and their statistics -------------------------------------------------------------

def predictions(ev: Evaluator, cells: list[Cell], values: dict, delay: int, meas: dict | None = None,
                desc="predictions") -> dict:
    """{table: {cell id: {"row", "law", "ours": [q1, q2] or None, "thesis": [q1, q2]}}} (meas: the
    "measured" values, default the thesis's)."""
    meas = meas or thesis_values(cells)
    out = ev.batch([(cells, values, delay)], desc=desc)[0]
    by_ggl = set(ev.last_ggl[0]) if ev.last_ggl else set()
    # a cell whose run fails in the reduced ODE (it stops near the singular set, where the DAE passes
    # through) is predicted by the GGL DAE, and marked so
    failed = [c for c in cells if out[c.id] is None]
    dae = {}
    if failed and ev.formulation != "ggl":
        dae = ev.batch([(failed, values, delay)], desc=desc + " (GGL DAE)", formulation="ggl")[0]
    res = {}
    for c in cells:
        v = {"row": c.row, "law": c.law, "ours": out[c.id], "thesis": meas[c.id]}
        if out[c.id] is None and dae.get(c.id) is not None:
            v.update(ours=dae[c.id], formulation="ggl")
        elif c.id in by_ggl:
            v.update(formulation="ggl")
        res.setdefault(c.table, {})[c.id] = v
    return res


def table_stats(table: str, cells: dict) -> dict:
    """Median and worst relative error |ours/thesis - 1|, ratio median, and the ordering of
    neighbouring radii and loads reproduced (per law and joint)."""
    rel, ratio = [], []
    for v in cells.values():
        if v["ours"] is None:
            continue
        for o, m in zip(v["ours"], v["thesis"]):
            rel.append(abs(o / m - 1.0))
            ratio.append(o / m)
    by = {(v["law"], v["row"]): v for v in cells.values()}
    rows = sorted({v["row"] for v in cells.values()})
    agree = total = 0
    for (law, row), v in by.items():
        for nb in _neighbours(table, row, rows):
            w = by.get((law, nb))
            if w is None or v["ours"] is None or w["ours"] is None:
                continue
            for j in (0, 1):
                dt = w["thesis"][j] - v["thesis"][j]
                do = w["ours"][j] - v["ours"][j]
                if dt == 0:
                    continue
                total += 1
                agree += (dt > 0) == (do > 0)
    return {"n": len(rel), "median_rel_error": st.median(rel) if rel else float("nan"),
            "worst_rel_error": max(rel) if rel else float("nan"),
            "median_ratio": st.median(ratio) if ratio else float("nan"),
            "order_agree": agree, "order_pairs": total,
            "order_fraction": agree / total if total else float("nan"),
            "failed": sum(v["ours"] is None for v in cells.values()),
            "dae": sum(v.get("formulation") == "ggl" for v in cells.values())}


def _neighbours(table: str, row: str, rows: list[str]) -> list[str]:
    """The next radius (same load) and the next load (same radius, trajectory or movement) among
    the rows present."""
    a, b = row.split("/")
    if table in ("5-3", "5-5", "5-7"):
        radii = sorted({float(x.split("/")[0]) for x in rows if x.split("/")[1] == b})
        loads = sorted({int(x.split("/")[1]) for x in rows if x.split("/")[0] == a})
        r, load = float(a), int(b)
        out = []
        i, j = radii.index(r), loads.index(load)
        if i + 1 < len(radii):
            out.append(f"{radii[i + 1]:g}/{load}")
        if j + 1 < len(loads):
            out.append(f"{r:g}/{loads[j + 1]}")
        return out
    return [f"{a}/100"] if b == "0" and f"{a}/100" in rows else []


def averages(cells: dict) -> dict:
    """{row: {law: (ours average or None, thesis average of the two joints)}}."""
    out = {}
    for v in cells.values():
        o = None if v["ours"] is None else 0.5 * (v["ours"][0] + v["ours"][1])
        out.setdefault(v["row"], {})[v["law"]] = (o, 0.5 * (v["thesis"][0] + v["thesis"][1]))
    return out


def qualitative(pred: dict) -> dict:
    """Adaptive vs non-adaptive at r = 0.2 m, f = 0.2 Hz, 100 g (Table 5-7/5-8), and how often the
    average norm grows from one load to the next (circle tables), ours and the thesis's."""
    out = {}
    t = pred.get("5-7", {})
    av = averages(t).get("0.2/100", {})
    for a, b in (("ABS", "BS"), ("APD", "PD")):
        if a in av and b in av and av[a][0] is not None and av[b][0] is not None:
            out[f"{a}<{b}@0.2/100,0.2Hz"] = {"ours": [av[a][0], av[b][0]], "thesis": [av[a][1], av[b][1]],
                                            "ours_adaptive_better": av[a][0] < av[b][0],
                                            "thesis_adaptive_better": av[a][1] < av[b][1]}
    grow = {}
    for tab in ("5-3", "5-5", "5-7"):
        if tab not in pred:
            continue
        avg = averages(pred[tab])
        go = gt = n = 0
        for row, laws in avg.items():
            r, load = row.split("/")
            loads = sorted({int(x.split("/")[1]) for x in avg if x.split("/")[0] == r})
            j = loads.index(int(load))
            if j + 1 >= len(loads):
                continue
            nxt = avg.get(f"{r}/{loads[j + 1]}")
            if not nxt:
                continue
            for law, (o, m) in laws.items():
                if law in nxt and o is not None and nxt[law][0] is not None:
                    n += 1
                    go += nxt[law][0] > o
                    gt += nxt[law][1] > m
        grow[tab] = {"ours": go, "thesis": gt, "pairs": n}
    out["load_growth"] = grow
    return out


# The stability probe: the README cell (ABS, r = 0.15 m, f = 0.1 Hz, 100 g) and the 0 g / 261 g
# cells at r = 0.05 m with gear play, for several contact dampings (the FMU default is 2 N.m.s/rad).
PROBE = [  # (row, play (rad), gear_damping (N.m.s/rad), Coulomb friction (N.m))
    ("0.15/100", 0.0, 2.0, 0.0), ("0.15/100", 2e-4, 2.0, 0.0), ("0.15/100", 1e-3, 2.0, 0.0),
    ("0.15/100", 1e-3, 5.0, 0.0), ("0.15/100", 1e-3, 20.0, 0.0), ("0.15/100", 1e-3, 50.0, 0.0),
    ("0.05/0", 1e-3, 20.0, 0.2), ("0.05/261", 1e-3, 20.0, 0.2), ("0.05/0", 2e-3, 20.0, 0.2),
    ("0.05/261", 2e-3, 20.0, 0.2), ("0.05/0", 1e-3, 20.0, 1.5), ("0.05/261", 1e-3, 20.0, 1.5),
]


def stability_probe(ev: Evaluator) -> list[dict]:
    """The closed loop with gear play (both joints) at the probe's dampings and frictions: norms, or
    the failure and its time. Needs the plant's drive train."""
    cases = []
    for k, (row, play, damp, fc) in enumerate(PROBE):
        r, load = row.split("/")
        cell = Cell(f"probe{k}", FIT_TABLE, row, "ABS", "circle", float(r), 0.1, int(load))
        extra = [f"plant.backlash{i}={play!r}" for i in (1, 2)] + [f"plant.friction_coulomb{i}={fc!r}" for i in (1, 2)]
        extra.append(f"plant.gear_damping={damp!r}")
        cases.append(dict(case_for(cell, {}, DELAY_START, ev.seed, ev.formulation, extra), id=f"probe{k}"))
    with ev.progress.phase("probe", len(cases)):
        results = ev.run(cases, desc="probe", count=False)
    out = []
    for (row, play, damp, fc), r in zip(PROBE, results):
        o = {"row": row, "play": play, "damping": damp, "coulomb": fc}
        if "error" in r:
            import re
            m = re.search(r"t = ([0-9.]+) s", r["error"])
            o["failed_at"] = float(m.group(1)) if m else None
            o["error"] = r["error"][:240]
        else:
            o["norms"] = [r["norms"]["norm_q1_deg"], r["norms"]["norm_q2_deg"]]
        out.append(o)
    return out


TWIN_TABLES = ("5-1", "5-3", "5-5", "5-7", "5-9")  # the per-joint tables; 5-2 ... 5-10 average the same runs


def twin_cells(ev: Evaluator, formulations=("ode", "ggl"), tables=TWIN_TABLES, laws=C.LAWS, preset=None) -> dict:
    """Every run behind Tables 5-1 to 5-10 with the committed twin preset (fivebar.twin), in each
    plant formulation: which runs reach their end, where the reduced ODE stops, and the wall time
    per run (the worker's, from the result; a run from the run cache reports the wall time it had
    when it was computed). "ode_then_ggl" is the rule of scripts/cosim.py --twin and of
    predictions(): the reduced ODE, and the GGL DAE where it stopped (the stopped run's time
    counts too)."""
    import re
    from .twin import twin_case
    cells = [c for t in tables for c in table_cells(t, laws=laws)]
    runs = {}
    for c in cells:
        runs.setdefault(run_id(c), c)
    out = {"runs": len(runs), "cells": len(cells), "tables": list(tables), "laws": list(laws)}
    by_form = {}
    for form in formulations:
        cases = []
        for rid, c in runs.items():
            case = twin_case(rid, c.law, c.task, c.radius, c.frequency, c.load, path=preset)
            if case is None:
                raise FileNotFoundError("no committed twin preset (docs/calibration.json)")
            cases.append(dict(case, formulation=form))
        with ev.progress.phase(f"twin cells, {form}", len(cases)):
            res = ev.run(cases, desc=f"twin cells ({form})", count=False)
        by_form[form] = {r["id"]: r for r in res}
        ok = [r for r in res if "error" not in r]
        stopped = {}
        for r in res:
            if "error" in r:
                # the step at which the loop failed (the FMU messages the error quotes can include an
                # earlier run's of the same instance)
                m = re.search(r"failed at step \d+ \(t = ([0-9.eE+-]+) s\)", r["error"])
                stopped[r["id"]] = (float(m.group(1)) if m and "reduced ODE stopped" in r["error"]
                                    else r["error"][:200])
        out[form] = {"completed": len(ok), "stopped": stopped,
                     "wall_s": sum(r["wall_s"] for r in res),
                     "wall_s_per_run": sum(r["wall_s"] for r in ok) / len(ok) if ok else None,
                     "sim_s": sum(r["duration"] for r in ok),
                     "wall_per_sim_s": (sum(r["wall_s"] for r in ok) / sum(r["duration"] for r in ok)) if ok else None}
    if "ode" in by_form and "ggl" in by_form:
        stopped = list(out["ode"]["stopped"])
        both = [k for k in by_form["ode"] if k not in stopped]
        out["ode_then_ggl"] = {
            "completed": len(both) + sum("error" not in by_form["ggl"][k] for k in stopped),
            "rerun_with_ggl": len(stopped),
            "wall_s": out["ode"]["wall_s"] + sum(by_form["ggl"][k]["wall_s"] for k in stopped)}
        # the same runs in both formulations: the cost ratio per run, and how far the norms differ
        ratio = [by_form["ggl"][k]["wall_s"] / by_form["ode"][k]["wall_s"] for k in both
                 if "error" not in by_form["ggl"][k]]
        rel = []
        for k in both:
            a, b = by_form["ode"][k], by_form["ggl"][k]
            if "error" in b:
                continue
            if "steady" in a:
                pairs = [(x, y) for mv in ("D", "U") for x, y in zip(a["steady"][mv], b["steady"][mv])]
            else:
                pairs = [(a["norms"][n], b["norms"][n]) for n in ("norm_q1_deg", "norm_q2_deg")]
            rel += [abs(x / y - 1.0) for x, y in pairs if y]
        ratio.sort()
        rel.sort()
        out["ggl_over_ode"] = {"runs": len(ratio), "median_wall_ratio": ratio[len(ratio) // 2] if ratio else None,
                               "median_rel_norm_difference": rel[len(rel) // 2] if rel else None,
                               "max_rel_norm_difference": rel[-1] if rel else None}
    return out


def provenance() -> dict:
    import platform
    import subprocess
    from .fmu import ROOT
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                                check=True).stdout.strip()
    except Exception:
        commit = "unknown"
    return {"commit": commit, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "machine": platform.node(), "python": sys.version.split()[0]}


def asdict_param(p: Param) -> dict:
    return asdict(p)
