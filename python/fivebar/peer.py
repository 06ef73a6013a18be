"""An honest pure-Python peer of our FMU closed loop.

The same closed loop as `scripts/cosim.py` with the ABS controller on the circle r = 0.2 m,
f = 0.2 Hz, at the 0.8 ms sample of chapter 5, written the way a careful scientist would in
numpy + scipy: the reduced ODE (2.8)-(2.10) integrated by `scipy.integrate.solve_ivp` (RK45)
over each zero-order-hold interval, the controller of chapter 5 (encoder quantization,
velocity filter (5.1), inverse kinematics, σ, ρ, regressor, adaptive backstepping (4.11)-(4.12)
with the corrected Λ_o, torque -> voltage by inverting (5.2), backlash compensation, 15 V
limit), and the DC motors of (5.2).

Independent of the Rust code (written from the thesis and docs/model.md, docs/control.md), so
it doubles as a cross-check: `--csv` writes its trajectory for comparison with the FMU loop. It
imports nothing from the rest of this package.

    python bench/python_peer.py --duration 2 [--csv out/peer.csv]
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

G_ACC = 9.81
M = [0.1950, 0.1950, 0.2538, 0.2538]
A = [0.46, 0.46, 0.46, 0.46]
L = [0.3367, 0.3367, 0.24, 0.24]
INERTIA = [4.567e-3, 4.567e-3, 8.626e-3, 8.626e-3]
C_BASE = 0.424
GEAR, KT, KE, RES, VMAX = 99.0, 0.02282, 0.02282, 0.640, 15.0


def theta_of(load: float) -> np.ndarray:
    """Θ of section 2.1 with a point load at the tip of link 3 (docs/model.md)."""
    m1, m2, m3, m4 = M
    a1, a2, a3, _ = A
    l1, l2, l3, l4 = L
    i1, i2, i3, i4 = INERTIA
    g, ml = G_ACC, load
    return np.array([
        m1 * l1 ** 2 + m3 * a1 ** 2 + i1 + ml * a1 ** 2,
        m2 * l2 ** 2 + m4 * a2 ** 2 + i2,
        m3 * l3 ** 2 + i3 + ml * a3 ** 2,
        m4 * l4 ** 2 + i4,
        m3 * a1 * l3 + ml * a1 * a3,
        m4 * a2 * l4,
        (m1 * l1 + m3 * a1 + ml * a1) * g,
        (m2 * l2 + m4 * a2) * g,
        (m3 * l3 + ml * a3) * g,
        m4 * l4 * g,
    ])


def sigma(q1: float, q2: float) -> np.ndarray:
    """q' = σ(q): intersection of the circles about the elbows, end effector left of elbow1->elbow2."""
    a1, a2, a3, a4 = A
    p1 = np.array([a1 * math.cos(q1), a1 * math.sin(q1)])
    p2 = np.array([C_BASE + a2 * math.cos(q2), a2 * math.sin(q2)])
    d = p2 - p1
    dist = math.hypot(d[0], d[1])
    if not (abs(a3 - a4) < dist < a3 + a4):
        raise ValueError(f"loop does not close at q = ({q1}, {q2})")
    along = (a3 * a3 - a4 * a4 + dist * dist) / (2 * dist)
    h = math.sqrt(max(a3 * a3 - along * along, 0.0))
    u = d / dist
    e = p1 + u * along + np.array([-u[1], u[0]]) * h
    q13 = math.atan2(e[1] - p1[1], e[0] - p1[0])
    q24 = math.atan2(e[1] - p2[1], e[0] - p2[0])
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi
    return np.array([q1, q2, wrap(q13 - q1), wrap(q24 - q2)])


def phi_q(qp):
    a1, a2, a3, a4 = A
    q1, q2, q3, q4 = qp
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    s13, c13, s24, c24 = math.sin(q1 + q3), math.cos(q1 + q3), math.sin(q2 + q4), math.cos(q2 + q4)
    return np.array([
        [-a1 * s1 - a3 * s13, a2 * s2 + a4 * s24, -a3 * s13, a4 * s24],
        [a1 * c1 + a3 * c13, -a2 * c2 - a4 * c24, a3 * c13, -a4 * c24],
    ])


def phi_q_dot(qp, qpd):
    a1, a2, a3, a4 = A
    q1, q2, q3, q4 = qp
    w1, w2, w13, w24 = qpd[0], qpd[1], qpd[0] + qpd[2], qpd[1] + qpd[3]
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    s13, c13, s24, c24 = math.sin(q1 + q3), math.cos(q1 + q3), math.sin(q2 + q4), math.cos(q2 + q4)
    return np.array([
        [-a1 * c1 * w1 - a3 * c13 * w13, a2 * c2 * w2 + a4 * c24 * w24, -a3 * c13 * w13, a4 * c24 * w24],
        [-a1 * s1 * w1 - a3 * s13 * w13, a2 * s2 * w2 + a4 * s24 * w24, -a3 * s13 * w13, a4 * s24 * w24],
    ])


def rho_rhodot(qp, qdot):
    """ρ (2.14) and ρ̇ (2.16) for Φ_q' = [A B]: ρ = [I; -B⁻¹A], ρ̇ = [0; -B⁻¹ Φ̇_q' ρ]."""
    pq = phi_q(qp)
    binv = np.linalg.inv(pq[:, 2:])
    rho = np.vstack([np.eye(2), -binv @ pq[:, :2]])
    qpd = rho @ qdot
    rho_dot = np.vstack([np.zeros((2, 2)), -binv @ (phi_q_dot(qp, qpd) @ rho)])
    return rho, rho_dot, qpd


def regressor(qp, qpd, rho, rho_dot):
    """D_o, C_o (2, 2, 10) and g_o (2, 10) of (2.17), from the printed entries of section 2.1."""
    r31, r32, r41, r42 = rho[2, 0], rho[2, 1], rho[3, 0], rho[3, 1]
    p31, p32, p41, p42 = rho_dot[2, 0], rho_dot[2, 1], rho_dot[3, 0], rho_dot[3, 1]
    w1, w2, w3, w4 = qpd
    q1, q2, q3, q4 = qp
    s3, c3, s4, c4 = math.sin(q3), math.cos(q3), math.sin(q4), math.cos(q4)
    d = np.zeros((2, 2, 10))
    c = np.zeros((2, 2, 10))
    g = np.zeros((2, 10))
    d[0, 0, [0, 2, 3, 4]] = [1.0, (1 + r31) ** 2, r41 ** 2, 2 * (1 + r31) * c3]
    d[0, 1, [2, 3, 4, 5]] = [(1 + r31) * r32, (1 + r42) * r41, r32 * c3, r41 * c4]
    d[1, 0] = d[0, 1]
    d[1, 1, [1, 2, 3, 5]] = [1.0, r32 ** 2, (1 + r42) ** 2, 2 * (1 + r42) * c4]
    c[0, 0, [2, 3, 4]] = [(1 + r31) * p31, r41 * p41, p31 * c3 - (1 + r31) * w3 * s3]
    c[0, 1, [2, 3, 4, 5]] = [(1 + r31) * p32, r41 * p42, p32 * c3 - (w1 + w3) * r32 * s3, r41 * w2 * s4]
    c[1, 0, [2, 3, 4, 5]] = [r32 * p31, (1 + r42) * p41, r32 * w1 * s3, p41 * c4 - (w2 + w4) * r41 * s4]
    c[1, 1, [2, 3, 5]] = [r32 * p32, (1 + r42) * p42, p42 * c4 - (1 + r42) * w4 * s4]
    g[0, [6, 8, 9]] = [math.cos(q1), (1 + r31) * math.cos(q1 + q3), r41 * math.cos(q2 + q4)]
    g[1, [7, 8, 9]] = [math.cos(q2), r32 * math.cos(q1 + q3), (1 + r42) * math.cos(q2 + q4)]
    return d, c, g


def plant_rhs(theta, u):
    def f(_t, x):
        qp = sigma(x[0], x[1])
        qdot = x[2:]
        rho, rho_dot, qpd = rho_rhodot(qp, qdot)
        d, c, g = regressor(qp, qpd, rho, rho_dot)
        dm, cm, gv = d @ theta, c @ theta, g @ theta
        qdd = np.linalg.solve(dm, u - cm @ qdot - gv)
        return np.concatenate([qdot, qdd])
    return f


def ik_motion(p, pd, pdd):
    """Inverse kinematics of position, velocity, acceleration, working mode q3 < 0 < q4."""
    a1, a2, a3, a4 = A
    q = np.zeros(4)
    qd = np.zeros(4)
    qdd = np.zeros(4)
    for ia, ip, aa, ap, base, sign in ((0, 2, a1, a3, -C_BASE / 2, -1.0), (1, 3, a2, a4, C_BASE / 2, 1.0)):
        px, py = p[0] - base, p[1]
        cp = (px * px + py * py - aa * aa - ap * ap) / (2 * aa * ap)
        qpas = sign * math.acos(cp)
        qact = math.atan2(py, px) - math.atan2(ap * math.sin(qpas), aa + ap * math.cos(qpas))
        s, c, s2, c2 = math.sin(qact), math.cos(qact), math.sin(qact + qpas), math.cos(qact + qpas)
        jac = np.array([[-aa * s - ap * s2, -ap * s2], [aa * c + ap * c2, ap * c2]])
        w = np.linalg.solve(jac, pd)
        ws = w[0] + w[1]
        jdw = np.array([-aa * c * w[0] ** 2 - ap * c2 * ws ** 2, -aa * s * w[0] ** 2 - ap * s2 * ws ** 2])
        acc = np.linalg.solve(jac, pdd - jdw)
        q[ia], q[ip], qd[ia], qd[ip], qdd[ia], qdd[ip] = qact, qpas, w[0], w[1], acc[0], acc[1]
    return q, qd, qdd


def circle(t, r, f):
    w = 2 * math.pi * f
    s, c = math.sin(w * t), math.cos(w * t)
    return (np.array([-r * s, 0.85 - r + r * c]), np.array([-r * w * c, -r * w * s]),
            np.array([r * w * w * s, -r * w * w * c]))


def run(duration=20.0, r=0.2, f=0.2, load=0.0, ts=0.8e-3, tau=0.1, counts=99000.0, backlash=True,
        rtol=1e-8, atol=1e-10, progress=False, delay=1):
    """delay: samples between a measurement and the application of the voltage computed from it
    (before the first computation completes the voltage is 0)."""
    theta = theta_of(load)
    c_gain = np.array([20.0, 20.0, 80.0, 80.0])
    gamma = np.array([30.0] * 7 + [60.0, 150.0, 150.0])
    theta_hat = np.array([0.08, 0.08, 0.02, 0.02, 0.03, 0.03, 1.8, 1.8, 0.6, 0.6])
    n = int(round(duration / ts))
    # The robot starts at rest at the first reference point.
    q0, _, _ = ik_motion(*circle(0.0, r, f))
    x = np.array([q0[0], q0[1], 0.0, 0.0])
    step = 2 * math.pi / counts if counts > 0 else 0.0
    p_prev = np.zeros(2)
    v_prev = np.zeros(2)
    computed = []  # the voltages computed so far, applied `delay` samples later
    rows = []
    for k in range(n):
        t = k * ts
        # Controller sample: quantize, filter (5.1), reference, law, voltage.
        p = np.round(x[:2] / step) * step if step else x[:2].copy()
        pr, prd, prdd = circle(t, r, f)
        qd_ref, qdd_ref, qddd_ref = ik_motion(pr, prd, prdd)
        qref, qref_d, qref_dd = qd_ref[:2], qdd_ref[:2], qddd_ref[:2]
        # The filter (5.1) starts from the reference's rate at t = 0 (docs/control.md).
        v = qref_d.copy() if k == 0 else (p - p_prev + tau * v_prev) / (tau + ts)
        qp = sigma(p[0], p[1])
        rho, rho_dot, qpd = rho_rhodot(qp, v)
        d, cm, g = regressor(qp, qpd, rho, rho_dot)
        e = p - qref
        edot = v - qref_d
        alpha = -c_gain[:2] * e
        alpha_dot = -c_gain[:2] * edot
        z = edot - alpha
        acc = qref_dd + alpha_dot
        vel = qref_d + alpha
        lam = -(np.einsum("jkn,k->jn", d, acc) + np.einsum("jkn,k->jn", cm, vel) + g)
        u = -c_gain[2:] * z - e - lam @ theta_hat
        va = RES * u / (GEAR * KT) + KE * GEAR * v
        if backlash:
            va = np.where(va > 0.01, va + np.array([0.05, 0.35]), np.where(va < -0.01, va - 0.65, va))
        va = np.clip(va, -VMAX, VMAX)
        computed.append(va)
        va = computed[k - delay] if k >= delay else np.zeros(2)
        theta_hat = theta_hat + ts * (lam.T @ z) / gamma
        p_prev, v_prev = p, v
        # DC motors (5.2) with the plant's link speeds at t_k, torque held over the step.
        tau_m = GEAR * KT / RES * (np.clip(va, -VMAX, VMAX) - KE * GEAR * x[2:])
        rows.append((t, x[0], x[1], x[2], x[3], qref[0], qref[1], va[0], va[1], tau_m[0], tau_m[1]))
        sol = solve_ivp(plant_rhs(theta, tau_m), (t, t + ts), x, method="RK45", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        x = sol.y[:, -1]
        if progress and k % 2500 == 0:
            print(f"  t = {t:6.2f} s", file=sys.stderr)
    return np.array(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--radius", type=float, default=0.2)
    ap.add_argument("--frequency", type=float, default=0.2)
    ap.add_argument("--load", type=float, default=0.0, help="kg")
    ap.add_argument("--counts", type=float, default=99000.0, help="encoder counts per link revolution, 0 = off")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--csv")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = run(args.duration, args.radius, args.frequency, args.load, counts=args.counts, rtol=args.rtol, atol=args.atol, progress=True)
    wall = time.perf_counter() - t0
    err = np.degrees(rows[:, 5:7] - rows[:, 1:3])
    norms = np.linalg.norm(err, axis=0)
    print(f"python peer: {len(rows)} samples, {args.duration} s simulated in {wall:.2f} s wall "
          f"({wall / len(rows) * 1e6:.0f} us per sample)")
    print(f"error norms (deg): q1 {norms[0]:.4f}, q2 {norms[1]:.4f}, average {norms.mean():.4f}")
    if args.csv:
        np.savetxt(args.csv, rows, delimiter=",", header="t,q1,q2,dq1,dq2,q1d,q2d,Va1,Va2,tau1,tau2", comments="")
