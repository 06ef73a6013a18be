//! The drive train's physics in all three plants (docs/model.md, "Drive train"):
//! * friction: the mechanical energy lost equals the work of the friction torques ∫ Q'ᵀq̇' dt;
//! * a run that comes to rest under Coulomb friction takes a bounded number of solver steps per
//!   communication step, the same late as early (no chattering at zero velocity);
//! * gear play: inside the play link and motor move freely (the link as the unactuated rigid
//!   plant, the motor-side inertia with u / J_m), contact transmits torque, and an undamped
//!   contact conserves the total energy (links + motor sides + contact springs) up to the work
//!   of the inputs; with damping the contact only dissipates;
//! * snapshots with the motor-side states restore bit-identically.
mod plant_common;

use fivebar_core::physics::{DriveTrain, Friction, Gear, RobotParams, Vec2};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig, PlantOutput};
use plant_common::config1;

const FORMULATIONS: [Formulation; 3] = [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde];

fn friction() -> Friction {
    Friction {
        coulomb: [0.05, 0.08, 0.01, 0.02],
        viscous: [0.02, 0.01, 0.002, 0.001],
        stribeck: [0.02, 0.0, 0.005, 0.0],
        stribeck_velocity: 0.2,
        velocity_scale: 0.05,
    }
}

fn cfg(f: Formulation, params: RobotParams, drive: DriveTrain, rtol: f64) -> PlantConfig {
    PlantConfig { params, formulation: f, rtol, atol: rtol * 1e-2, drive, ..PlantConfig::default() }
}

/// The tight relative tolerance of the energy tests (as in plant_energy.rs: the index-1 DAE's
/// drift off the constraint manifold shows in its energy at looser ones).
const TIGHT: f64 = 1e-12;

/// Runs `n` steps of `h` with the torque `u` from (q0, q̇0); returns the outputs (n + 1) and the
/// solver steps of each communication step.
fn run(cfg: PlantConfig, q0: Vec2, qd0: Vec2, u: Vec2, h: f64, n: usize) -> (Vec<PlantOutput>, Vec<u64>) {
    let mut p = new_plant(cfg, q0, qd0).expect("plant");
    let mut out = vec![p.output()];
    let mut steps = Vec::with_capacity(n);
    for k in 0..n {
        let before = p.stats().steps;
        p.step(u, h).unwrap_or_else(|e| panic!("{:?} step {k} at t = {}: {e}", cfg.formulation, k as f64 * h));
        steps.push(p.stats().steps - before);
        out.push(p.output());
    }
    (out, steps)
}

/// ∫ P dt by the composite Simpson rule over samples `h` apart (an even number of intervals).
fn simpson(p: &[f64], h: f64) -> f64 {
    assert!(p.len() % 2 == 1);
    let mut s = p[0] + p[p.len() - 1];
    for (k, v) in p.iter().enumerate().take(p.len() - 1).skip(1) {
        s += if k % 2 == 1 { 4.0 * v } else { 2.0 * v };
    }
    s * h / 3.0
}

#[test]
fn friction_dissipates_exactly_its_work() {
    let fr = friction();
    let drive = DriveTrain { friction: fr, ..DriveTrain::default() };
    // The free fall from Configuration 1 (u = 0) for 0.48 s (the ODE reaches the singularity
    // threshold at 0.498 s), sampled every 0.1 ms.
    let (h, n) = (1e-4, 4800);
    for f in FORMULATIONS {
        let (out, _) = run(cfg(f, RobotParams::thesis(), drive, TIGHT), config1(), Vec2::zeros(), Vec2::zeros(), h, n);
        let power: Vec<f64> = out.iter().map(|o| fr.power(&o.qd)).collect();
        // Simpson on h and 2h, Richardson-extrapolated; the difference estimates the error.
        let fine = simpson(&power, h);
        let coarse = simpson(&power.iter().step_by(2).copied().collect::<Vec<_>>(), 2.0 * h);
        let quad_err = (fine - coarse).abs() / 15.0;
        let work = fine + (fine - coarse) / 15.0;
        let lost = out[n].energy - out[0].energy;
        let moved = (out[n].q - out[0].q).abs().max();
        println!(
            "{f:?}: E0 = {:.4} J, ΔE = {lost:.9e} J, ∫Q'ᵀq̇' dt = {work:.9e} J, difference {:.2e} J (quadrature ~{quad_err:.1e}), moved {moved:.3} rad",
            out[0].energy,
            lost - work
        );
        assert!(moved > 0.1, "{f:?}: the robot barely moved ({moved} rad)");
        assert!(work < -0.01, "{f:?}: friction did too little work ({work} J) for the test to mean anything");
        // The balance holds to 1e-8 of E0, the bound of plant_energy.rs at the same tolerance
        // (IDA restarts at order 1 at each of the 4800 communication points, and the index-1
        // DAE drifts off the constraint manifold); the quadrature is far more accurate.
        let e0 = out[0].energy.abs();
        assert!(quad_err <= 1e-3 * 1e-8 * e0, "{f:?}: the quadrature is too coarse ({quad_err:e} J)");
        assert!((lost - work).abs() <= 1e-8 * e0, "{f:?}: ΔE = {lost} J but the friction work is {work} J");
        // And without the passive joints' share (a plant that ignored Q'3, Q'4) it would not.
        let active_only = Friction {
            coulomb: [fr.coulomb[0], fr.coulomb[1], 0.0, 0.0],
            viscous: [fr.viscous[0], fr.viscous[1], 0.0, 0.0],
            stribeck: [fr.stribeck[0], fr.stribeck[1], 0.0, 0.0],
            ..fr
        };
        let w12 = simpson(&out.iter().map(|o| active_only.power(&o.qd)).collect::<Vec<_>>(), h);
        assert!((lost - w12).abs() > 1e3 * (lost - work).abs(), "{f:?}: the passive joints' friction has no effect");
    }
}

/// Coulomb and Stribeck friction on all joints (breakaway 0.4 N·m on joints 1, 2, 0.07 N·m on
/// 3, 4) and the robot without gravity.
fn stopping_friction() -> (Friction, RobotParams) {
    let fr = Friction {
        coulomb: [0.3, 0.3, 0.05, 0.05],
        viscous: [0.0; 4],
        stribeck: [0.1, 0.1, 0.02, 0.02],
        stribeck_velocity: 0.1,
        velocity_scale: 0.01,
    };
    let mut params = RobotParams::thesis();
    params.g = 0.0;
    (fr, params)
}

/// From q̇ = (2, -1.5) rad/s without gravity the Coulomb (and Stribeck) torques stop the robot;
/// the regularised law then leaves an exponential decay of time constant D/(F_c/ω_s) (a few
/// ms), which no solver needs to resolve by chattering. After rest (t ≥ 1 s) every
/// communication step of the ODE takes one Runge-Kutta step (the at-rest system is linear,
/// q̈ = -D⁻¹ ρᵀ diag((F_c+F_s)/ω_s) ρ q̇, whose largest eigenvalue at Configuration 1 is
/// 1330 1/s: |h λ| = 1.1, inside DP5's stability interval of about 3.3), and IDA takes as many
/// steps in the last second as in the second (a chattering solver would take more the longer it
/// stays at rest, with error-test failures).
#[test]
fn coming_to_rest_under_coulomb_friction_does_not_chatter() {
    let (fr, params) = stopping_friction();
    let drive = DriveTrain { friction: fr, ..DriveTrain::default() };
    let (h, n) = (0.8e-3, 3750); // 3 s
    let per_s = 1250;
    for f in FORMULATIONS {
        let (out, steps) = run(cfg(f, params, drive, 1e-8), config1(), Vec2::new(2.0, -1.5), Vec2::zeros(), h, n);
        let rest = out.iter().position(|o| o.qd.abs().max() < 1e-3).expect("the robot comes to rest");
        let window = |k: usize| steps[k * per_s..(k + 1) * per_s].iter().sum::<u64>();
        let (s0, s1, s2) = (window(0), window(1), window(2));
        println!(
            "{f:?}: at rest (|q̇'| < 1e-3 rad/s) after {:.3} s; solver steps in s 1, 2, 3: {s0}, {s1}, {s2}; |q̇'| at 3 s {:.1e}",
            rest as f64 * h,
            out[n].qd.abs().max()
        );
        assert!(rest as f64 * h < 1.0, "{f:?}: not at rest within 1 s");
        assert!(s2 <= s1, "{f:?}: more solver steps in the third second ({s2}) than in the second ({s1})");
        if f == Formulation::ReducedOde {
            assert_eq!(s1, per_s as u64, "{f:?}: more than one Runge-Kutta step per communication step at rest");
        } else {
            // IDA restarts at order 1 at every communication point; at rest a restart costs at
            // most what it costs in the motion (the first second).
            assert!(s1 <= s0, "{f:?}: at rest {s1} steps per second, in motion {s0}");
        }
    }
}

/// The same stop with gear play (damped contacts): the motor sides, which have no friction of
/// their own, bounce in the play and lose speed at each contact; the solvers resolve each contact
/// and take one step per communication step in between.
#[test]
fn coming_to_rest_with_gear_play_does_not_chatter() {
    let (fr, params) = stopping_friction();
    let drive = DriveTrain { friction: fr, gear: gear(5.0) };
    let (h, n) = (0.8e-3, 5000); // 4 s
    let per_s = 1250;
    for f in FORMULATIONS {
        let (out, steps) = run(cfg(f, params, drive, 1e-8), config1(), Vec2::new(2.0, -1.5), Vec2::zeros(), h, n);
        let window = |k: usize| steps[k * per_s..(k + 1) * per_s].iter().sum::<u64>();
        let w: Vec<u64> = (0..4).map(window).collect();
        let g = gear(5.0);
        let in_contact = |o: &PlantOutput| {
            (0..2).map(|i| ((o.motor_q[i] - o.q[i]).abs() > 0.5 * g.backlash[i]) as usize).sum::<usize>()
        };
        let contact_steps =
            |k: usize| out[k * per_s + 1..(k + 1) * per_s + 1].iter().filter(|o| in_contact(o) > 0).count();
        let c: Vec<usize> = (0..4).map(contact_steps).collect();
        let last = &out[n];
        println!(
            "{f:?}: solver steps in s 1..4: {w:?}, communication steps in contact {c:?}; at 4 s |q̇'| = {:.1e} rad/s, |ωm| = {:.1e} rad/s",
            last.qd.abs().max(),
            last.motor_qd.abs().max()
        );
        let free: Vec<usize> =
            (0..n).filter(|&k| k > per_s && in_contact(&out[k]) == 0 && in_contact(&out[k + 1]) == 0).collect();
        let free_steps: u64 = free.iter().map(|&k| steps[k]).sum();
        println!("   {} communication steps after 1 s free of contact take {free_steps} solver steps", free.len());
        assert!(last.qd.abs().max() < 1e-2 && last.motor_qd.abs().max() < 0.1, "{f:?}: not at rest: {last:?}");
        // Between contacts nothing accelerates (IDA's restart step is the whole communication
        // step, the Runge-Kutta trial step is accepted): at most 1.25 solver steps per
        // communication step, where a chattering solver would take many.
        assert!(
            free_steps as f64 <= 1.25 * free.len() as f64,
            "{f:?}: {free_steps} solver steps for {} contact-free communication steps",
            free.len()
        );
        // The contacts die out as the motor sides lose speed.
        assert!(c[3] < c[1], "{f:?}: the motors keep rattling: {c:?} steps in contact");
    }
}

fn gear(d: f64) -> Gear {
    Gear { backlash: [0.03, 0.02], stiffness: 2000.0, damping: d, motor_inertia: [0.05, 0.04] }
}

/// Total energy minus the work of the inputs on the motor sides (exact under zero-order hold:
/// u·Δθm per step).
fn energy_minus_work(out: &[PlantOutput], u: Vec2) -> Vec<f64> {
    out.iter().map(|o| o.energy - out[0].energy - u.dot(&(o.motor_q - out[0].motor_q))).collect()
}

#[test]
fn inside_the_play_link_and_motor_move_freely_until_contact() {
    let g = gear(5.0);
    let drive = DriveTrain { gear: g, ..DriveTrain::default() };
    let u = Vec2::new(0.02, -0.015);
    let (h, n) = (0.8e-3, 500);
    for f in FORMULATIONS {
        let (out, _) = run(cfg(f, RobotParams::thesis(), drive, 1e-10), config1(), Vec2::zeros(), u, h, n);
        // The rigid plant without actuator torque: the link's motion inside the play.
        let (free, _) = run(
            cfg(f, RobotParams::thesis(), DriveTrain::default(), 1e-10),
            config1(),
            Vec2::zeros(),
            Vec2::zeros(),
            h,
            n,
        );
        let q0 = Vec2::new(out[0].q[0], out[0].q[1]);
        let in_play = |o: &PlantOutput| (0..2).all(|i| (o.motor_q[i] - o.q[i]).abs() < 0.5 * g.backlash[i]);
        let contact = out.iter().position(|o| !in_play(o)).expect("the play closes within 0.4 s");
        assert!(contact > 20, "{f:?}: contact after only {contact} steps");
        let (mut dq, mut dm): (f64, f64) = (0.0, 0.0);
        for (o, fo) in out[..contact].iter().zip(&free) {
            dq = dq.max((o.q - fo.q).abs().max());
            for i in 0..2 {
                let t = o.t;
                let expect = q0[i] + 0.5 * u[i] / g.motor_inertia[i] * t * t;
                dm = dm.max((o.motor_q[i] - expect).abs());
            }
        }
        // After the contact the link leaves the free motion and the motor the parabola.
        let after = contact + 100;
        let link_dev = (out[after].q - free[after].q).abs().max();
        let t = out[after].t;
        let motor_dev = (0..2)
            .map(|i| (out[after].motor_q[i] - q0[i] - 0.5 * u[i] / g.motor_inertia[i] * t * t).abs())
            .fold(0.0, f64::max);
        println!(
            "{f:?}: contact at t = {:.4} s; before it |q - q_free| ≤ {dq:.1e} rad, |θm - (q0 + u t²/2J)| ≤ {dm:.1e} rad; 80 ms later {link_dev:.2e}, {motor_dev:.2e} rad",
            out[contact].t
        );
        assert!(dq <= 1e-8, "{f:?}: inside the play the link is {dq:e} rad off the free motion");
        assert!(dm <= 1e-9, "{f:?}: inside the play the motor is {dm:e} rad off u t²/(2 J_m)");
        assert!(
            link_dev > 1e-4 && motor_dev > 1e-4,
            "{f:?}: the contact transmits nothing ({link_dev:e}, {motor_dev:e})"
        );
    }
}

#[test]
fn undamped_contact_conserves_energy_and_damping_only_dissipates() {
    let u = Vec2::new(0.3, -0.2);
    let (h, n) = (0.8e-3, 500);
    for f in FORMULATIONS {
        let elastic = DriveTrain { gear: gear(0.0), ..DriveTrain::default() };
        let (out, _) = run(cfg(f, RobotParams::thesis(), elastic, TIGHT), config1(), Vec2::zeros(), u, h, n);
        let contacts = out
            .windows(2)
            .filter(|w| {
                let inside = |o: &PlantOutput| (o.motor_q[0] - o.q[0]).abs() < 0.015;
                inside(&w[0]) != inside(&w[1])
            })
            .count();
        let balance = energy_minus_work(&out, u);
        let drift = balance.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = out.iter().map(|o| (o.energy - out[0].energy).abs()).fold(0.0, f64::max);
        println!("{f:?}: d = 0, {contacts} contact changes on gear 1, |E - E0 - W| ≤ {drift:.2e} J (energy swing {scale:.3} J)");
        assert!(contacts >= 2, "{f:?}: the play was crossed {contacts} times");
        assert!(drift <= 1e-8 * scale.max(1.0), "{f:?}: an elastic contact changed the energy by {drift:e} J");

        let damped = DriveTrain { gear: gear(5.0), ..DriveTrain::default() };
        let (out, _) = run(cfg(f, RobotParams::thesis(), damped, TIGHT), config1(), Vec2::zeros(), u, h, n);
        let balance = energy_minus_work(&out, u);
        let rise = balance.windows(2).map(|w| w[1] - w[0]).fold(f64::NEG_INFINITY, f64::max);
        println!("{f:?}: d = 5, dissipated {:.4e} J, largest rise of E - W in a step {rise:.1e} J", -balance[n]);
        assert!(balance[n] < -1e-3, "{f:?}: the damped contact dissipated only {} J", -balance[n]);
        assert!(rise <= 1e-8, "{f:?}: the damped contact supplied energy ({rise:e} J in one step)");
    }
}

#[test]
fn snapshots_with_motor_states_restore_bit_identically() {
    let drive = DriveTrain { friction: friction(), gear: gear(5.0) };
    let u = Vec2::new(0.3, -0.2);
    for (f, len) in [(Formulation::Ggl, 16), (Formulation::Index1, 14), (Formulation::ReducedOde, 8)] {
        let mut a = new_plant(cfg(f, RobotParams::thesis(), drive, 1e-8), config1(), Vec2::zeros()).unwrap();
        for _ in 0..100 {
            a.step(u, 0.8e-3).unwrap();
        }
        let s = a.snapshot();
        assert_eq!(s.len, len, "{f:?}");
        let mut b = new_plant(cfg(f, RobotParams::thesis(), drive, 1e-8), config1(), Vec2::zeros()).unwrap();
        b.restore(&s).unwrap();
        for _ in 0..100 {
            a.step(u, 0.8e-3).unwrap();
            b.step(u, 0.8e-3).unwrap();
        }
        let (oa, ob) = (a.output(), b.output());
        assert_eq!(oa.q, ob.q, "{f:?}");
        assert_eq!(oa.motor_q, ob.motor_q, "{f:?}");
        assert_eq!(oa.energy.to_bits(), ob.energy.to_bits(), "{f:?}");
        // A snapshot of the rigid plant does not fit.
        let rigid =
            new_plant(cfg(f, RobotParams::thesis(), DriveTrain::default(), 1e-8), config1(), Vec2::zeros()).unwrap();
        assert!(b.restore(&rigid.snapshot()).is_err(), "{f:?}");
    }
}
