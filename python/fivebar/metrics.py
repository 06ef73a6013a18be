"""Error norms in the thesis's sense.

The thesis's tables report, per joint, the 2-norm of the sampled joint-error
sequence e_k = q_d(t_k) - q(t_k) in degrees, ||e||_2 = sqrt(sum_k e_k^2), over
all 0.8 ms samples of a run, and the "average" is the mean of the q1 and q2
norms. The set-point tables report the steady-state error (the error at the
end of each movement) in degrees.

q is what the robot's encoders measure: the thesis's encoders are built into the
motors (section 5.1), so with a drive train whose play separates the motor shaft
from the link, q_i is the plant's motor_angle{i}. A plant without that output, or
with a rigid drive train (motor_angle{i} is then q{i} exactly), gives the link angle.
"""

from __future__ import annotations

import math

import numpy as np

DEG = 180.0 / math.pi


def joint_errors_deg(res, window: tuple[float, float] | None = None):
    """(t, e1, e2) with e_i = q_id - q_i (the encoder angle) in degrees, optionally in a time window."""
    t = res.t
    q = "motor_angle" if "plant.motor_angle1" in res.columns else "q"
    e1 = (res.col("controller.q1d") - res.col(f"plant.{q}1")) * DEG
    e2 = (res.col("controller.q2d") - res.col(f"plant.{q}2")) * DEG
    if window is not None:
        m = (t >= window[0]) & (t < window[1])
        return t[m], e1[m], e2[m]
    return t, e1, e2


def thesis_norms(res, window=None) -> dict:
    _, e1, e2 = joint_errors_deg(res, window)
    n1 = float(np.linalg.norm(e1))
    n2 = float(np.linalg.norm(e2))
    return {
        "norm_q1_deg": n1,
        "norm_q2_deg": n2,
        "norm_avg_deg": 0.5 * (n1 + n2),
        "rms_q1_deg": float(np.sqrt(np.mean(e1 ** 2))),
        "rms_q2_deg": float(np.sqrt(np.mean(e2 ** 2))),
        "max_abs_q1_deg": float(np.max(np.abs(e1))),
        "max_abs_q2_deg": float(np.max(np.abs(e2))),
        "samples": int(e1.size),
    }


def steady_state_error(res, t_end: float, avg_window: float = 0.05) -> tuple[float, float]:
    """Joint errors q_d - q (degrees) at the end of a movement, averaged over
    the last avg_window seconds before t_end (removes sample-level jitter)."""
    t, e1, e2 = joint_errors_deg(res, (t_end - avg_window, t_end))
    return float(np.mean(e1)), float(np.mean(e2))


def norms_text(nm: dict) -> str:
    return (f"error norms (thesis: 2-norm of the sampled joint error, degrees, {nm['samples']} samples):\n"
            f"  ||q1d - q1|| = {nm['norm_q1_deg']:.4f} deg, ||q2d - q2|| = {nm['norm_q2_deg']:.4f} deg, "
            f"average = {nm['norm_avg_deg']:.4f} deg\n"
            f"  RMS: q1 {nm['rms_q1_deg']:.4f} deg, q2 {nm['rms_q2_deg']:.4f} deg; "
            f"max |e|: q1 {nm['max_abs_q1_deg']:.4f} deg, q2 {nm['max_abs_q2_deg']:.4f} deg")
