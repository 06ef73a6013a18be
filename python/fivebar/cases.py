"""The thesis's runs as case dictionaries (plain data: picklable for Dask).

A case: {"id", "controller" (ABS/BS/APD/PD), "task" (setpoint/circle/line/square),
"radius", "frequency", "load" (g), "formulation", "duration" (s, None = nominal),
"settings" (logical controller settings, see config.settings_params), "param" (list of
"NAME=VALUE" overrides), "windows" (time windows for the norms)}.

Chapters 3 and 4 are simulations in the thesis: continuous-time control on exact
states. Through the FMUs the controller is always the sampled chapter-5 one; the
"simulation" cases switch off what the FMUs allow (encoder quantization, backlash
voltage compensation, driver saturation) and keep the 0.8 ms sampling and the
velocity filter (5.1). That difference is stated in the results.
"""

from __future__ import annotations

THETA0_SIM = [0.1] * 6 + [1.0] * 4          # section 3.2 / 4.2
THETA0_EXP = [0.08, 0.08, 0.02, 0.02, 0.03, 0.03, 1.8, 1.8, 0.6, 0.6]  # sections 5.2 / 5.3
GAMMA = [30.0] * 7 + [60.0, 150.0, 150.0]
GAMMA_PD = [10.0] * 10                       # set-point APD: gamma_pd,i = 10 (slots 3..10 used)

# The chapters 3-4 simulations are continuous-time in the thesis: no computation delay either
# (with tau = 0 the one-sample delay destabilises the chapter-4 gains; docs/control.md, "Timing").
SIM_INTERFACE = {"counts_per_rev": 0, "backlash_compensation": 0, "motor_backlash": 0, "Vmax": 1.0e6, "tau": 0.0,
                 "computation_delay": 0}

SET_POINT_SIM = {  # section 3.2, Cases 1-3
    "ABS": {1: {"c": [3, 3, 10, 10]}, 2: {"c": [30, 30, 1, 1]}, 3: {"c": [2.1, 2.1, 7.2, 7.2]}},
    "APD": {1: {"kp": [31, 31], "kv": [10, 10]}, 2: {"kp": [31, 31], "kv": [1, 1]},
            3: {"kp": [16, 16], "kv": [7.2, 7.2]}},
}
TRACKING_SIM = {  # section 4.2.1, Cases 1-3
    "ABS": {1: {"c": [20, 20, 80, 80]}, 2: {"c": [50, 50, 32, 32]}, 3: {"c": [10, 10, 40, 40]}},
    "APD": {1: {"kp": [1600, 1600], "kv": [80, 80]}, 2: {"kp": [1600, 1600], "kv": [32, 32]},
            3: {"kp": [400, 400], "kv": [40, 40]}},
}
# Chapter-5 virtual experiment: the FMUs' defaults are the section-5.3 settings (sampling,
# filter (5.1), quantization, (5.2), 15 V, backlash compensation); the motor gets the voltage
# dead zone that the compensation of section 5.1 inverts (as in the Rust reproduce_ch5).
EXP_INTERFACE = {"motor_backlash": 1, "backlash_compensation": 1}
SET_POINT_EXP = {"c": [3, 3, 10, 10], "kp": [35, 35], "kv": [11, 11], "theta0": THETA0_EXP,
                 "gamma": GAMMA, "gamma_pd": GAMMA_PD, **EXP_INTERFACE}
TRACKING_EXP = {"c": [20, 20, 80, 80], "kp": [1600, 1600], "kv": [80, 80], "theta0": THETA0_EXP,
                "gamma": GAMMA, **EXP_INTERFACE}

# The master-independent loop (docs/control.md, "Timing"): the controller applies what it
# computed one sample earlier and the motor reports its armature current at the communication
# point, so no FMU's outputs depend on inputs set at the same point and every co-simulation master
# (Gauss-Seidel, Jacobi/libcosim) gives the same signals. The committed SSP uses it.
MASTER_INDEPENDENT = {"computation_delay": 1, "motor_output_mode": 2}

LAWS = ["ABS", "BS", "APD", "PD"]
LOADS = [0, 100, 161, 261]
RADII = [0.05, 0.1, 0.15, 0.2]
FREQS = [0.05, 0.1, 0.2]
SWITCH = 5.0  # s per set-point movement (Configuration 1 -> 2 at t = 0, 2 -> 1 at t = 5 s)


def case(cid, controller, task, radius=None, frequency=None, load=0, settings=None, duration=None,
         formulation="ggl", param=None, kind="norm"):
    return {"id": cid, "controller": controller, "task": task, "radius": radius, "frequency": frequency,
            "load": load, "settings": dict(settings or {}), "duration": duration, "formulation": formulation,
            "param": list(param or []), "kind": kind}


def chapter3():
    out = []
    for law, cs in SET_POINT_SIM.items():
        for n, s in cs.items():
            st = dict(SIM_INTERFACE, theta0=THETA0_SIM, gamma=GAMMA, gamma_pd=GAMMA_PD, switch_time=SWITCH, **s)
            out.append(case(f"ch3/{law}/case{n}", law, "setpoint", settings=st, duration=2 * SWITCH,
                            kind="setpoint"))
    return out


def chapter4():
    out = []
    for law, cs in TRACKING_SIM.items():
        for n, s in cs.items():
            st = dict(SIM_INTERFACE, theta0=THETA0_SIM, gamma=GAMMA, **s)
            out.append(case(f"ch4/{law}/circle/case{n}", law, "circle", 0.2, 0.2, settings=st))
        for task in ("line", "square"):
            st = dict(SIM_INTERFACE, theta0=THETA0_SIM, gamma=GAMMA, **cs[1])
            out.append(case(f"ch4/{law}/{task}", law, task, settings=st))
    return out


def chapter5_setpoint():
    return [case(f"ch5/setpoint/{law}/load{load}", law, "setpoint", load=load,
                 settings=dict(SET_POINT_EXP, switch_time=SWITCH), duration=2 * SWITCH, kind="setpoint")
            for law in LAWS for load in (0, 100)]


def chapter5_grid():
    """The chapter-5 tracking grid: 4 laws x 4 loads x 4 radii x 3 frequencies (192 circles)
    plus line and square with 0 and 100 g for each law (16)."""
    out = []
    for law in LAWS:
        for f in FREQS:
            for r in RADII:
                for load in LOADS:
                    out.append(case(f"ch5/circle/{law}/f{f:g}/r{r:g}/load{load}", law, "circle", r, f, load,
                                    settings=TRACKING_EXP))
        for task in ("line", "square"):
            for load in (0, 100):
                out.append(case(f"ch5/{task}/{law}/load{load}", law, task, load=load, settings=TRACKING_EXP))
    return out


def chapter5_sensitivity():
    """What dominates the chapter-5 error: ABS and BS on the hardest circle (r = 0.2 m, f = 0.2 Hz,
    261 g) with the velocity filter's tau = 0.01 s instead of 0.1 s, and without quantization; and
    the effect of the timing model: all four laws there with zero computation delay."""
    out = []
    for law in ("ABS", "BS"):
        for tag, extra in (("tau0.01", {"tau": 0.01}), ("noquant", {"counts_per_rev": 0})):
            out.append(case(f"ch5s/{law}/{tag}", law, "circle", 0.2, 0.2, 261, settings=dict(TRACKING_EXP, **extra)))
    for law in LAWS:
        out.append(case(f"ch5s/{law}/delay0", law, "circle", 0.2, 0.2, 261,
                        settings=dict(TRACKING_EXP, computation_delay=0)))
    return out


def all_cases():
    return chapter3() + chapter4() + chapter5_setpoint() + chapter5_grid() + chapter5_sensitivity()
