"""The closed loop controller -> motor -> plant through three co-simulation FMUs, driven by
raw ctypes calls (fivebar.fmu's fast path). The FMUs are the workspace's (ClosedLoop(law key),
from fmus.toml) or any FMI 2.0 or 3.0 co-simulation FMUs with the interface INTERFACE
(ClosedLoop.from_fmus); docs/python.md describes the API.

Order of calls at each communication point t_k = k*h (k = 0..N-1), the same
as the Rust closed loop core/src/control/closed_loop.rs (run_sampled):

  1. get plant outputs y_p(t_k)                (q1, q2, dq1, dq2, ...)
  2. set controller inputs q1, q2 := the encoder angles of y_p(t_k) (SENSORS)
  3. get controller outputs: sample k           (Va1, Va2, q1d, q2d, ...; with computation_delay
     d >= 1, the default, the voltage computed from the measurement of sample k - d; with d = 0
     the sample due at t_k evaluated from the inputs just set, direct feedthrough)
  4. set motor inputs Va1, Va2 := Va_k; w1, w2 := the motor-shaft rates of y_p(t_k) (SENSORS)
  5. get motor outputs tau_k, i_k               ((5.2) of the inputs just set in output_mode 1, the
     default; the armature current of the state in output_mode 2)
  6. set plant inputs tau1, tau2 := tau_k
  7. doStep controller, motor, plant over [t_k, t_k+h] (the controller commits sample k, the
     motor's state (inductance) and the plant advance with their inputs held)

fmi2GetReal after fmi2SetReal in FMI 2.0's stepComplete state returns the outputs for
the new inputs (the controller with computation_delay = 0 and the motor in output_mode 1 are
direct feedthrough).

order="jacobi" is the other classical master (libcosim's fixed-step algorithm): at t_k get the
outputs of all three FMUs (computed with the inputs of the previous exchange), then set every
input from them, then doStep all three. The two orders give the same signals exactly when no
FMU's outputs depend on inputs set at the same communication point: the controller with
computation_delay >= 1 and the motor with output_mode = 2 (docs/control.md, "Timing"). This is Rust's
y = plant.output(); out = controller.sample(q); m = motor.output(Va, w); plant.step(tau);
motor.step(Va, w). t_k is computed as k*h (no accumulation). Row k of the record
holds the plant outputs at t_k, the controller's sample k and the motor outputs applied
over [t_k, t_k+h].
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import manifest
from .fmu import FMU, FMUError, pool

H = 0.0008  # communication step = thesis sampling period (s)
ORDERS = ("gauss-seidel", "jacobi")

# What each FMU of the loop must declare (all Real): the wiring of the module documentation.
# The record of a role holds these outputs first, then the role's other Real outputs.
INTERFACE = {
    "plant": {"inputs": ["tau1", "tau2"], "outputs": ["q1", "q2", "dq1", "dq2"]},
    "controller": {"inputs": ["q1", "q2"], "outputs": ["Va1", "Va2"]},
    "motor": {"inputs": ["Va1", "Va2", "w1", "w2"], "outputs": ["tau1", "tau2"]},
}

# Where the controller's encoders and the motors' back EMF read the plant: the motor-side angle
# and rate (the thesis's encoders sit on the motor shafts, and the back EMF (5.2) is that of the
# rotor). A plant that declares motor_angle{i} and motor_rate{i} (ParallelRobot) is read there;
# without gear play they are the link's q{i}, dq{i} bit for bit, with it they differ by the play.
# Any other plant is read at q{i}, dq{i}.
SENSORS = {"angle": (("motor_angle1", "motor_angle2"), ("q1", "q2")),
           "rate": (("motor_rate1", "motor_rate2"), ("dq1", "dq2"))}


def sensor_columns(columns: list[str], which: str) -> int:
    """Index in the plant record `columns` of the pair SENSORS[which] the loop reads (the two
    are adjacent: a declared family, or the interface's first outputs)."""
    for pair in SENSORS[which]:
        if pair[0] in columns:
            i = columns.index(pair[0])
            if columns[i + 1:i + 2] == [pair[1]]:
                return i
    raise FMUError(f"the plant declares neither {' nor '.join('/'.join(p) for p in SENSORS[which])} as adjacent Real outputs")


@dataclass
class Result:
    t: np.ndarray
    columns: list[str]
    data: np.ndarray  # (N, ncol)
    timing: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def col(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def has(self, name: str) -> bool:
        return name in self.columns

    def write_csv(self, path) -> None:
        hdr = ",".join(["time"] + self.columns)
        np.savetxt(path, np.column_stack([self.t, self.data]), delimiter=",", header=hdr,
                   comments="", fmt="%.17g")


def check_interface(fmu: FMU, role: str) -> None:
    """Raises FMUError naming what `fmu` lacks to serve as `role` (INTERFACE)."""
    want = INTERFACE[role]
    for causality, names in (("input", want["inputs"]), ("output", want["outputs"])):
        for n in names:
            if not fmu.has(n):
                raise FMUError(f"{fmu.name} cannot be the {role} of the loop: it declares no {causality} '{n}' "
                               f"(the {role} needs inputs {want['inputs']} and outputs {want['outputs']}; "
                               f"it has inputs {fmu.inputs}, outputs {fmu.outputs})")
            v = fmu.var(n)
            if v.causality != causality or v.type != "Real":
                raise FMUError(f"{fmu.name}.{n} is a {v.type} {v.causality}; the {role} of the loop needs a "
                               f"Real {causality} '{n}'")


def _order(fmu: FMU, role: str, locals_too: bool = False) -> list[str]:
    first = INTERFACE[role]["outputs"]
    rest = [n for n in fmu.outputs if n not in first and fmu.var(n).type == "Real"]
    if locals_too:
        rest += [v.name for v in fmu.vars.values() if v.causality == "local" and v.type == "Real"]
    return first + rest


class ClosedLoop:
    """Three FMU instances wired together (INTERFACE); reusable across runs.

    ClosedLoop(law) takes the workspace's FMUs of fmus.toml (law: ABS, BS, APD, PD) from a pool
    (one instance per process, fmi2Reset between runs); fmi=3 takes their FMI 3.0 FMUs
    (target/fmu/fmi3/), which give the same signals bit for bit. ClosedLoop.from_fmus takes any
    three."""

    def __init__(self, controller: str, fmu_pool=None, fmi: int = 2):
        m = manifest.load()
        if controller not in m.controllers:
            raise ValueError(f"controller must be one of {list(m.controllers)} (fmus.toml), got {controller!r}")
        p = fmu_pool or pool()
        self._wire(p.get(m.plant, "plant", fmi), p.get(m.motor, "motor", fmi),
                   p.get(m.controllers[controller], "controller", fmi), controller)

    @classmethod
    def from_fmus(cls, plant: FMU, motor: FMU, controller: FMU, key: str | None = None) -> "ClosedLoop":
        """The loop over three instantiated FMUs (fivebar.fmu.FMU), e.g. of one's own. Each must
        declare its role's INTERFACE; `key` labels the controller in Result.meta (default: its
        model name). The caller owns the instances (FMU.free when done)."""
        self = cls.__new__(cls)
        self._wire(plant, motor, controller, key or controller.name)
        return self

    def _wire(self, plant: FMU, motor: FMU, ctrl: FMU, key: str) -> None:
        self.controller_key = key
        self.plant, self.motor, self.ctrl = plant, motor, ctrl
        self.by_role = {"plant": self.plant, "motor": self.motor, "controller": self.ctrl}
        for role, f in self.by_role.items():
            check_interface(f, role)
            f.reset()

    def run(self, params: dict | None = None, duration: float = 20.0, h: float = H,
            progress: bool = False, tolerance: float | None = None, start_on_reference: bool = True,
            record_locals: bool = False, start_on_trajectory: bool = False,
            order: str = "gauss-seidel") -> Result:
        """params: {role: {name: value}} with role in plant/motor/controller.

        record_locals: also record every Real local (der(...), lambda, mu, W, Va_eff, ...) at
        every step, after the outputs.

        start_on_reference: for the tracking tasks (controller task 2-4) the robot starts at
        rest at q_d(0) (as the Rust loop: Trajectory::initial_state, StartState::AtRest),
        read from the controller FMU's q1d, q2d after its initialization, unless the plant's
        q1/q2 are given in params. The set point starts at the plant's default (Configuration 1).

        order: "gauss-seidel" (the module documentation's sequence) or "jacobi" (get all
        outputs, then set all inputs, then step all).

        start_on_trajectory: the robot starts exactly on the trajectory of a tracking task:
        q = q_d(0) and q' = q'_d(0), read from the controller FMU's reference outputs q1d, q2d,
        dq1d, dq2d at t = 0 (each unless given in params; implies start_on_reference)."""
        params = params or {}
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        jacobi = order == "jacobi"
        for role in params:
            if role not in self.by_role:
                raise ValueError(f"unknown role {role}")
        n = int(round(duration / h))
        if n < 1:
            raise ValueError("duration shorter than one step")
        plant, motor, ctrl = self.plant, self.motor, self.ctrl
        for f in (plant, motor, ctrl):
            f.reset()
        stop = n * h
        t_init0 = time.perf_counter()
        plant_params = dict(params.get("plant", {}))
        want_q = (start_on_reference or start_on_trajectory) and not ("q1" in plant_params or "q2" in plant_params)
        want_dq = start_on_trajectory and not ("dq1" in plant_params or "dq2" in plant_params)
        if want_q or want_dq:
            ref = self.reference_start(params.get("controller", {}), stop, tolerance, rates=want_dq)
            if ref is not None:
                if want_q:
                    plant_params["q1"], plant_params["q2"] = ref[0], ref[1]
                if want_dq:
                    plant_params["dq1"], plant_params["dq2"] = ref[2], ref[3]
        # -- initialization: plant, then controller (inputs = plant's initial q),
        #    then motor (inputs = controller's initial Va and plant's dq)
        plant.initialize(plant_params, 0.0, stop, tolerance)
        pcols = _order(plant, "plant", record_locals)
        ccols = _order(ctrl, "controller", record_locals)
        mcols = _order(motor, "motor", record_locals)
        y0 = plant.get_reals([plant.var(c).vr for c in pcols])
        iq, iw = sensor_columns(pcols, "angle"), sensor_columns(pcols, "rate")
        for k, val in params.get("controller", {}).items():
            ctrl.set_value(k, val)
        ctrl.enter_initialization(0.0, stop, tolerance)
        ctrl.set_reals([ctrl.var("q1").vr, ctrl.var("q2").vr], y0[iq:iq + 2])
        ctrl.exit_initialization()
        va0 = ctrl.get_reals([ctrl.var("Va1").vr, ctrl.var("Va2").vr])
        for k, val in params.get("motor", {}).items():
            motor.set_value(k, val)
        motor.enter_initialization(0.0, stop, tolerance)
        motor.set_reals([motor.var(x).vr for x in ("Va1", "Va2", "w1", "w2")], list(va0) + list(y0[iw:iw + 2]))
        motor.exit_initialization()
        t_init = time.perf_counter() - t_init0

        # -- preallocated records and value-reference arrays
        P = np.empty((n, len(pcols)))
        C = np.empty((n, len(ccols)))
        M = np.empty((n, len(mcols)))
        vr_p_out = plant.vr_array(pcols)
        vr_c_out = ctrl.vr_array(ccols)
        vr_m_out = motor.vr_array(mcols)
        vr_c_in = ctrl.vr_array(["q1", "q2"])
        vr_m_va = motor.vr_array(["Va1", "Va2"])
        vr_m_w = motor.vr_array(["w1", "w2"])
        vr_p_in = plant.vr_array(["tau1", "tau2"])
        np_, nc, nm = len(pcols), len(ccols), len(mcols)
        # get(vrs, n, address), set(vrs, n, address), step(t, h) of each instance, through the
        # version's ctypes prototypes (FMU.fast_get/fast_set/fast_step)
        get_p, set_p, step_p = plant.fast_get(), plant.fast_set(), plant.fast_step()
        get_c, set_c, step_c = ctrl.fast_get(), ctrl.fast_set(), ctrl.fast_step()
        get_m, set_m, step_m = motor.fast_get(), motor.fast_set(), motor.fast_step()
        baseP, baseC, baseM = P.ctypes.data, C.ctypes.data, M.ctypes.data
        sP, sC, sM = np_ * 8, nc * 8, nm * 8
        oq, ow = iq * 8, iw * 8
        pc = time.perf_counter

        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n, unit="step", unit_scale=True, leave=False, mininterval=0.5, delay=2.0)
        chunk = 2500
        t_c = t_m = t_p = t_g = 0.0
        t0 = pc()
        k = 0
        while k < n:
            kend = min(n, k + chunk)
            for k in range(k, kend):
                t = k * h
                aP = baseP + k * sP
                aC = baseC + k * sC
                aM = baseM + k * sM
                a = pc()
                if jacobi:
                    s = get_p(vr_p_out, np_, aP)
                    s |= get_c(vr_c_out, nc, aC)
                    s |= get_m(vr_m_out, nm, aM)
                    s |= set_c(vr_c_in, 2, aP + oq)
                    s |= set_m(vr_m_va, 2, aC)
                    s |= set_m(vr_m_w, 2, aP + ow)
                    s |= set_p(vr_p_in, 2, aM)
                else:
                    s = get_p(vr_p_out, np_, aP)
                    s |= set_c(vr_c_in, 2, aP + oq)
                    s |= get_c(vr_c_out, nc, aC)
                    s |= set_m(vr_m_va, 2, aC)
                    s |= set_m(vr_m_w, 2, aP + ow)
                    s |= get_m(vr_m_out, nm, aM)
                    s |= set_p(vr_p_in, 2, aM)
                b = pc()
                s |= step_c(t, h)
                c = pc()
                s |= step_m(t, h)
                d = pc()
                s |= step_p(t, h)
                e = pc()
                t_g += b - a
                t_c += c - b
                t_m += d - c
                t_p += e - d
                if s > 1:
                    raise FMUError(self._which_failed(k, t))
            k = kend
            if bar is not None:
                bar.update(kend - bar.n)
        wall = pc() - t0
        if bar is not None:
            bar.close()
        tt = np.arange(n) * h
        cols = [f"plant.{c}" for c in pcols] + [f"controller.{c}" for c in ccols] + [f"motor.{c}" for c in mcols]
        data = np.hstack([P, C, M])
        timing = {
            "steps": n,
            "init_s": t_init,
            "loop_wall_s": wall,
            "doStep_controller_s": t_c,
            "doStep_motor_s": t_m,
            "doStep_plant_s": t_p,
        }
        timing["getset_s"] = t_g
        timing["doStep_total_s"] = t_c + t_m + t_p
        timing["python_s"] = wall - timing["doStep_total_s"] - t_g
        meta = {"controller": self.controller_key, "h": h, "duration": n * h, "order": order, "fmi": plant.fmi,
                "params": {r: dict(v) for r, v in params.items()}}
        return Result(tt, cols, data, timing, meta)

    def reference_start(self, cparams: dict, stop: float, tolerance=None, rates: bool = False):
        """q_d(0) of a tracking task from the controller FMU's outputs q1d, q2d (None for the set
        point); rates: (q1d, q2d, dq1d, dq2d) at t = 0."""
        ctrl = self.ctrl
        task = cparams.get("task", ctrl.start_value("task") if ctrl.has("task") else None)
        if task is None or int(float(task)) == 1:
            return None
        names = ["q1d", "q2d"] + (["dq1d", "dq2d"] if rates else [])
        missing = [n for n in names if not ctrl.has(n)]
        if missing:
            raise FMUError(f"{ctrl.name} declares no output {missing}: start_on_trajectory needs the reference "
                           f"and its rate at t = 0 (outputs {names}); use start_on_reference (q1d, q2d only)")
        ctrl.reset()
        ctrl.initialize(cparams, 0.0, stop, tolerance)
        ref = ctrl.get_reals([ctrl.var(n).vr for n in names])
        ctrl.reset()
        return tuple(float(x) for x in ref)

    def _which_failed(self, k, t):
        msgs = [m for m in (f.last_messages(3) for f in (self.ctrl, self.motor, self.plant)) if m]
        # the FMU that refused the call first: its message is the reason, a warning of another is not
        msgs.sort(key=lambda m: 0 if any(s in m for s in ("[Error]", "[Discard]", "[Fatal]")) else 1)
        return (f"an FMI call failed at step {k} (t = {t:.6f} s): " + ("; ".join(msgs) or "no message logged"))


def time_breakdown_text(tm: dict) -> str:
    w = tm["loop_wall_s"]
    n = tm["steps"]
    def pct(x):
        return 100.0 * x / w if w > 0 else 0.0
    lines = [
        f"loop wall time {w:.3f} s for {n} steps ({1e6 * w / n:.1f} us/step), init {tm['init_s'] * 1e3:.1f} ms",
        f"  inside doStep: controller {tm['doStep_controller_s']:.3f} s ({pct(tm['doStep_controller_s']):.0f}%), "
        f"motor {tm['doStep_motor_s']:.3f} s ({pct(tm['doStep_motor_s']):.0f}%), "
        f"plant {tm['doStep_plant_s']:.3f} s ({pct(tm['doStep_plant_s']):.0f}%)",
        f"  get/set calls (7 per step, incl. the controller's and motor's feedthrough evaluation): "
        f"{tm['getset_s']:.3f} s ({pct(tm['getset_s']):.0f}%)",
        f"  Python (loop, timers): {tm['python_s']:.3f} s ({pct(tm['python_s']):.0f}%)",
    ]
    return "\n".join(lines)
