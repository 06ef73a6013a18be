"""Mapping of the scripts' options (controller, task, radius, frequency, load,
formulation, --param NAME=VALUE) onto the parameters that the FMUs declare.

Names are read from each FMU's modelDescription; where the contract (issue 4)
leaves the exact spelling open, a short list of candidate spellings is tried
and a missing one is an error listing the declared parameters, never a
silent default.
"""

from __future__ import annotations

import math

from .fmu import FMUError, ROLE_ALIASES

TASKS = {"setpoint": 1, "circle": 2, "line": 3, "square": 4}
FORMULATIONS = {"ggl": 1, "index1": 2, "ode": 3}

CANDIDATES = {
    ("controller", "task"): ["task"],
    ("controller", "radius"): ["radius", "circle_r", "r", "circle_radius"],
    ("controller", "frequency"): ["frequency", "circle_f", "f", "circle_frequency"],
    ("plant", "load"): ["load_mass", "load"],
    ("plant", "formulation"): ["formulation"],
}


def resolve(fmu, role: str, what: str, required: bool = True) -> str | None:
    for n in CANDIDATES[(role, what)]:
        if fmu.has(n):
            return n
    if required:
        raise FMUError(f"{fmu.name} declares none of {CANDIDATES[(role, what)]} for '{what}' "
                       f"(parameters: {', '.join(fmu.parameters)})")
    return None


def parse_param_args(items: list[str] | None) -> list[tuple[str | None, str, str]]:
    """'NAME=VALUE' or 'ROLE.NAME=VALUE' -> (role or None, name, value)."""
    out = []
    for it in items or []:
        if "=" not in it:
            raise SystemExit(f"--param expects NAME=VALUE, got '{it}'")
        k, v = it.split("=", 1)
        k = k.strip()
        role = None
        if "." in k:
            pre, rest = k.split(".", 1)
            if pre.lower() in ROLE_ALIASES:
                role, k = ROLE_ALIASES[pre.lower()], rest
        out.append((role, k, v.strip()))
    return out


def apply_param_args(loop, params: dict, items) -> dict:
    """Adds --param entries into params {role: {name: value}}. An unqualified
    name goes to every FMU of the loop that declares it; one that no FMU
    declares is an error."""
    for role, name, val in parse_param_args(items) if items and isinstance(items[0], str) else (items or []):
        targets = [role] if role else [r for r, f in loop.by_role.items() if f.has(name)]
        if not targets:
            raise FMUError(f"no FMU of this loop declares '{name}': plant {loop.plant.parameters}; "
                           f"motor {loop.motor.parameters}; controller {loop.ctrl.parameters}")
        for r in targets:
            f = loop.by_role[r]
            f.var(name)  # raises with the list of declared names
            params.setdefault(r, {})[name] = val
    return params


def base_params(loop, task: str | None = None, radius: float | None = None, frequency: float | None = None,
                load_g: float | None = None, formulation: str | None = None) -> dict:
    """The parameters set by the high-level options (None = keep the FMU default)."""
    p = {"plant": {}, "motor": {}, "controller": {}}
    if task is not None:
        p["controller"][resolve(loop.ctrl, "controller", "task")] = TASKS[task]
    if radius is not None:
        p["controller"][resolve(loop.ctrl, "controller", "radius")] = radius
    if frequency is not None:
        p["controller"][resolve(loop.ctrl, "controller", "frequency")] = frequency
    if load_g is not None:
        p["plant"][resolve(loop.plant, "plant", "load")] = load_g / 1000.0
    if formulation is not None:
        p["plant"][resolve(loop.plant, "plant", "formulation")] = FORMULATIONS[formulation]
    return p


def nominal_duration(task: str, radius: float | None, frequency: float | None, loop=None,
                     overrides: dict | None = None) -> float:
    """One period of the circle (1/f), the line's travel 0.6 m / 0.1 m/s = 6 s, the square's
    perimeter 0.8 m / 0.1 m/s = 8 s (both computed from the controller FMU's geometry and speed,
    its start values or `overrides`), the set point 2 x switch time (read from the FMU when it
    declares it, else 5 s each way)."""
    overrides = overrides or {}
    if task == "circle":
        if frequency is None and loop is not None:
            n = resolve(loop.ctrl, "controller", "frequency")
            frequency = loop.ctrl.start_value(n)
        return 1.0 / float(frequency)
    if task in ("line", "square") and loop is not None:
        c = loop.ctrl

        def v(n):
            return float(overrides.get(n, c.start_value(n)))
        try:
            if task == "line":
                return math.hypot(v("line_x1") - v("line_x0"), v("line_y1") - v("line_y0")) / v("line_speed")
            pts = [(v(f"square_x{i}"), v(f"square_y{i}")) for i in range(1, 5)]
            per = sum(math.hypot(pts[(i + 1) % 4][0] - pts[i][0], pts[(i + 1) % 4][1] - pts[i][1]) for i in range(4))
            return per / v("square_speed")
        except FMUError:
            pass  # an FMU without these names: the thesis's values below
    if task == "line":
        return 6.0
    if task == "square":
        return 8.0
    if loop is not None:
        for n in ("switch_time", "t_switch"):
            if loop.ctrl.has(n) and loop.ctrl.start_value(n) is not None:
                return 2.0 * float(loop.ctrl.start_value(n))
    return 10.0


# -- logical settings -> FMU parameter names ------------------------------------------------

VECTOR_PATTERNS = ["{b}{i}", "{b}_{i}", "{b}[{i}]"]
VECTOR_BASES = {
    "c": ["c"],
    "kp": ["kp", "k_p", "Kp"],
    "kv": ["kv", "k_v", "Kv"],
    "gamma": ["gamma"],
    "gamma_pd": ["gamma_pd"],
    "theta0": ["theta0", "theta_0", "theta_hat0", "theta_init"],
    "theta_nominal": ["theta_nominal", "theta_n", "theta_nom"],
}
SCALAR_NAMES = {
    "counts_per_rev": ["counts_per_rev", "encoder_counts", "counts"],
    "tau": ["tau", "filter_tau", "tau_filter"],
    "backlash_compensation": ["backlash_compensation", "backlash_comp"],
    "Vmax": ["Vmax", "vmax", "V_max"],
    "switch_time": ["switch_time", "t_switch"],
    "Ts": ["Ts", "ts", "T_s"],
    "motor_backlash": ["backlash"],  # the motor's voltage dead zone (not the controller's compensation)
}


def vector_names(fmu, logical: str, n: int) -> list[str]:
    for b in VECTOR_BASES[logical]:
        for pat in VECTOR_PATTERNS:
            names = [pat.format(b=b, i=i) for i in range(1, n + 1)]
            if all(fmu.has(x) for x in names):
                return names
            # slots of a shorter vector (e.g. gamma_pd of the set-point APD) are allowed
            # only when the FMU declares that spelling for at least the first slot
    raise FMUError(f"{fmu.name} declares no vector '{logical}' of length {n} "
                   f"(parameters: {', '.join(fmu.parameters)})")


def scalar_name(fmu, logical: str) -> str:
    for n in SCALAR_NAMES[logical]:
        if fmu.has(n):
            return n
    raise FMUError(f"{fmu.name} declares none of {SCALAR_NAMES[logical]} "
                   f"(parameters: {', '.join(fmu.parameters)})")


IRRELEVANT = {
    "ABS": ("kp", "kv", "gamma_pd", "theta_nominal"),
    "BS": ("kp", "kv", "gamma", "gamma_pd", "theta0"),
    "APD": ("c", "theta_nominal"),
    "PD": ("c", "gamma", "gamma_pd", "theta0"),
}


def settings_params(loop, settings: dict) -> dict:
    """Logical controller/motor settings of a case ({'c': [..4], 'kp': [..2], 'theta0': [..10],
    'counts_per_rev': 0, 'Vmax': 1e3, ...}) -> {role: {fmu name: value}}. A setting whose
    FMU parameter does not exist on the loop's controller is an error, except vectors that the
    law does not use (IRRELEVANT: c for the PD laws, kp/kv for the backstepping laws, ...), which
    are skipped when that FMU does not declare them."""
    out = {"controller": {}, "motor": {}, "plant": {}}
    for k, v in settings.items():
        if k in VECTOR_BASES:
            try:
                names = vector_names(loop.ctrl, k, len(v))
            except FMUError:
                if k in IRRELEVANT.get(loop.controller_key, ()):
                    continue  # the law has no such parameter (e.g. c for the PD laws)
                raise
            for n, x in zip(names, v):
                out["controller"][n] = x
        elif k in SCALAR_NAMES:
            done = False
            roles = ("motor",) if k == "motor_backlash" else ("controller", "motor")
            for role in roles:
                f = loop.by_role[role]
                for n in SCALAR_NAMES[k]:
                    if f.has(n) and f.var(n).causality == "parameter":
                        out[role][n] = v
                        done = True
                        break
            if not done:
                raise FMUError(f"no FMU of the loop declares {SCALAR_NAMES[k]}")
        else:
            raise ValueError(f"unknown setting {k}")
    return out


def merge(*dicts) -> dict:
    out = {"plant": {}, "motor": {}, "controller": {}}
    for d in dicts:
        for r, v in (d or {}).items():
            out.setdefault(r, {}).update(v)
    return out
