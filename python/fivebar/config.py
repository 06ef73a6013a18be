"""Mapping of the scripts' options (controller, task, radius, frequency, load,
formulation, --param NAME=VALUE) onto the parameters that the FMUs declare.

Each option maps to one variable name; whether the FMU declares it, and its type, start value,
unit and [min, max], are read from that FMU's modelDescription (fivebar.fmu.FMU). A name the
FMU does not declare is an error listing the declared parameters, never a silent default.
"""

from __future__ import annotations

import math
import re

from .fmu import FMUError, role_of_prefix

# the codes of the controller's `task` and the plant's `formulation` (their descriptions in the
# modelDescriptions); the FMU's declared [min, max] checks them when they are set
TASKS = {"setpoint": 1, "circle": 2, "line": 3, "square": 4}
FORMULATIONS = {"ggl": 1, "index1": 2, "ode": 3}

# option -> (role, FMU variable)
OPTIONS = {
    "task": ("controller", "task"),
    "radius": ("controller", "circle_r"),
    "frequency": ("controller", "circle_f"),
    "load": ("plant", "load_mass"),
    "formulation": ("plant", "formulation"),
}


def resolve(fmu, role: str, what: str, required: bool = True) -> str | None:
    """The FMU variable of option `what` (OPTIONS), checked against the FMU's modelDescription."""
    r, name = OPTIONS[what]
    if r != role:
        raise ValueError(f"option '{what}' belongs to the {r}, not the {role}")
    if fmu.has(name):
        return name
    if required:
        raise FMUError(f"{fmu.name} declares no parameter '{name}' for the option '{what}' "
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
            r = role_of_prefix(pre)
            if r is not None:
                role, k = r, rest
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
    its start values or `overrides`), the set point 2 x the controller FMU's switch_time start
    value. Without a loop: the thesis's 6 s, 8 s and 2 x 5 s."""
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
        if task == "line":
            return math.hypot(v("line_x1") - v("line_x0"), v("line_y1") - v("line_y0")) / v("line_speed")
        pts = [(v(f"square_x{i}"), v(f"square_y{i}")) for i in range(1, 5)]
        per = sum(math.hypot(pts[(i + 1) % 4][0] - pts[i][0], pts[(i + 1) % 4][1] - pts[i][1]) for i in range(4))
        return per / v("square_speed")
    if task == "line":
        return 6.0
    if task == "square":
        return 8.0
    if loop is not None:
        return 2.0 * float(loop.ctrl.start_value("switch_time"))
    return 10.0


# -- logical settings -> FMU parameter names ------------------------------------------------

# vector settings: the controller's parameters <base><i> or <base>_<i>, i = 1..n (c1..c4,
# gamma_1..gamma_10, ...), found among the names its modelDescription declares
VECTORS = ("c", "kp", "kv", "gamma", "gamma_pd", "theta0", "theta_nominal")
# scalar settings: (FMU variable, roles searched; the parameter is set on each that declares it)
SCALARS = {
    "counts_per_rev": ("counts_per_rev", ("controller", "motor")),
    "tau": ("tau", ("controller", "motor")),
    "backlash_compensation": ("backlash_compensation", ("controller", "motor")),
    "Vmax": ("Vmax", ("controller", "motor")),
    "switch_time": ("switch_time", ("controller", "motor")),
    "Ts": ("Ts", ("controller", "motor")),
    "motor_backlash": ("backlash", ("motor",)),  # the motor's voltage dead zone (not the controller's compensation)
    "computation_delay": ("computation_delay", ("controller",)),
    "motor_output_mode": ("output_mode", ("motor",)),  # 1 direct (feedthrough), 2 state (no feedthrough)
}


def vector_names(fmu, logical: str, n: int) -> list[str]:
    """The n parameter names of vector `logical` in index order, as the FMU declares them."""
    pat = re.compile(rf"{re.escape(logical)}_?([1-9][0-9]*)")
    found = {}
    for name in fmu.parameters:
        m = pat.fullmatch(name)
        if m:
            found.setdefault(int(m.group(1)), []).append(name)
    if sorted(found) != list(range(1, n + 1)) or any(len(v) > 1 for v in found.values()):
        raise FMUError(f"{fmu.name} declares no vector '{logical}' of length {n} "
                       f"(its parameters {logical}<i>: {sorted(sum(found.values(), []))}; "
                       f"all parameters: {', '.join(fmu.parameters)})")
    return [found[i][0] for i in range(1, n + 1)]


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
        if k in VECTORS:
            try:
                names = vector_names(loop.ctrl, k, len(v))
            except FMUError:
                if k in IRRELEVANT.get(loop.controller_key, ()):
                    continue  # the law has no such parameter (e.g. c for the PD laws)
                raise
            for n, x in zip(names, v):
                out["controller"][n] = x
        elif k in SCALARS:
            n, roles = SCALARS[k]
            done = False
            for role in roles:
                f = loop.by_role[role]
                if f.has(n) and f.var(n).causality == "parameter":
                    out[role][n] = v
                    done = True
            if not done:
                raise FMUError(f"no FMU of the loop ({', '.join(roles)}) declares the parameter '{n}' "
                               f"for the setting '{k}'")
        else:
            raise ValueError(f"unknown setting {k}")
    return out


def merge(*dicts) -> dict:
    out = {"plant": {}, "motor": {}, "controller": {}}
    for d in dicts:
        for r, v in (d or {}).items():
            out.setdefault(r, {}).update(v)
    return out
