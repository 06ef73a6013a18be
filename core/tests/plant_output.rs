//! What `PlantOutput` reports besides the state: the Lagrange multipliers λ, the GGL multipliers
//! μ, the joint accelerations q̈' and der(q'), so that no user reads the solver's state layout.
//!
//! * They are the values of the plant's state (t, y, ẏ), bit for bit: for the DAE λ = y[8..10],
//!   μ = y[10..12] (GGL; 0 for index 1), q̈' = ẏ[4..8], der(q') = ẏ[0..4]; for the reduced ODE
//!   λ = μ = 0, der(q') = q̇' and q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16) with q̈ of the snapshot's ẋ.
//! * They satisfy the mechanics: the acceleration-level constraint Φ_q' q̈' + Φ̇_q' q̇' = 0 (the
//!   time derivative of Φ_q' q̇' = 0) for index 1 and the ODE, and for the DAEs the dynamics (2.1)
//!   D'(q') q̈' + C'(q', q̇') q̇' + g'(q') = u' + Φ_q'ᵀ λ with the held torque, and
//!   der(q') = q̇' + Φ_q'ᵀ μ (GGL) or q̇' (index 1), to the accuracy of the solver.
mod plant_common;

use fivebar_core::physics::dynamics::{c_prime, d_prime, g_prime};
use fivebar_core::physics::{Vec2, Vec4};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig};
use plant_common::*;

fn v4(s: &[f64], o: usize) -> Vec4 {
    Vec4::new(s[o], s[o + 1], s[o + 2], s[o + 3])
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn multipliers_and_accelerations_are_the_plant_state_and_satisfy_the_mechanics() {
    for f in [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde] {
        let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
        let (theta, geom) = (cfg.params.theta(), cfg.params.geometry());
        let mut p = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
        let mut inputs = Inputs::new(Scenario::Random { seed: 7, amp: 3.0 });
        // Largest residual of each equation and largest of its terms over the run.
        let (mut accel_res, mut accel_scale) = (0.0f64, 0.0f64);
        let (mut dyn_res, mut dyn_scale) = (0.0f64, 0.0f64);
        let (mut der_res, mut der_scale) = (0.0f64, 0.0f64);
        let mut max_lambda = 0.0f64;
        for _ in 0..500 {
            let u = inputs.torque(&p.output());
            p.step(u, H).unwrap();
            let (o, s) = (p.output(), p.snapshot());
            // Φ_q' q̈' + Φ̇_q' q̇' = 0.
            let (a1, a2) = (geom.phi_q(&o.q) * o.qdd, geom.phi_q_dot(&o.q, &o.qd) * o.qd);
            accel_res = accel_res.max((a1 + a2).norm());
            accel_scale = accel_scale.max(a1.norm().max(a2.norm()));
            match f {
                Formulation::Ggl | Formulation::Index1 => {
                    let ggl = f == Formulation::Ggl;
                    assert!(
                        same_bits(o.lambda.as_slice(), &s.y[8..10]),
                        "{f:?}: λ {:?} vs y {:?}",
                        o.lambda,
                        &s.y[8..10]
                    );
                    let mu = if ggl { s.y[10..12].to_vec() } else { vec![0.0, 0.0] };
                    assert!(same_bits(o.mu.as_slice(), &mu), "{f:?}: μ {:?}", o.mu);
                    assert!(same_bits(o.qdd.as_slice(), &s.yp[4..8]), "{f:?}: q̈' {:?}", o.qdd);
                    assert!(same_bits(o.der_q.as_slice(), &s.yp[0..4]), "{f:?}: der(q') {:?}", o.der_q);
                    // (2.1) with u' = (u1, u2, 0, 0).
                    let up = Vec4::new(u[0], u[1], 0.0, 0.0);
                    let pq = geom.phi_q(&o.q);
                    let terms = [
                        d_prime(&theta, &o.q) * o.qdd,
                        c_prime(&theta, &o.q, &o.qd) * o.qd,
                        g_prime(&theta, &o.q),
                        -up,
                        -(pq.transpose() * o.lambda),
                    ];
                    dyn_res = dyn_res.max(terms.iter().sum::<Vec4>().norm());
                    dyn_scale = dyn_scale.max(terms.iter().map(|t| t.norm()).fold(0.0, f64::max));
                    der_res = der_res.max((o.der_q - o.qd - pq.transpose() * o.mu).norm());
                    der_scale = der_scale.max(o.qd.norm());
                    max_lambda = max_lambda.max(o.lambda.norm());
                }
                Formulation::ReducedOde => {
                    assert_eq!((o.lambda, o.mu), (Vec2::zeros(), Vec2::zeros()), "ODE multipliers");
                    assert!(
                        same_bits(o.der_q.as_slice(), o.qd.as_slice()),
                        "ODE der(q') {:?} vs q̇' {:?}",
                        o.der_q,
                        o.qd
                    );
                    let (rho, rho_dot) = geom.rho_and_rho_dot(&o.q, &o.qd);
                    let qdd = rho * Vec2::new(s.yp[2], s.yp[3]) + rho_dot * Vec2::new(o.qd[0], o.qd[1]);
                    assert!(same_bits(o.qdd.as_slice(), qdd.as_slice()), "ODE q̈' {:?} vs {qdd:?}", o.qdd);
                    assert!(same_bits(&v4(&s.y, 0).as_slice()[..2], &o.q.as_slice()[..2]), "ODE q");
                }
            }
        }
        let rel = |r: f64, scale: f64| if scale > 0.0 { r / scale } else { r };
        let (ra, rd, rq) = (rel(accel_res, accel_scale), rel(dyn_res, dyn_scale), rel(der_res, der_scale));
        println!("{f:?}: relative residuals: acceleration constraint {ra:.1e}, (2.1) {rd:.1e}, der(q') {rq:.1e}; |λ| ≤ {max_lambda:.2e}");
        // Each equation holds to a small fraction of its largest term (the solver runs at
        // rtol 1e-8); a value from a wrong slot of y or ẏ would leave a residual of the order of
        // the terms themselves.
        // GGL imposes the constraint at the position and velocity levels only; its v̇ is the
        // derivative of IDA's interpolating polynomial, which meets the acceleration level only
        // to the accuracy of that derivative. Index 1 imposes it (F3), the ODE by construction.
        if f != Formulation::Ggl {
            assert!(ra < 1e-3, "{f:?}: acceleration-level constraint holds only to {ra:e} of its terms");
        }
        assert!(rd < 1e-3, "{f:?}: dynamics (2.1) hold only to {rd:e} of their terms");
        assert!(rq < 1e-3, "{f:?}: der(q') - q̇' - Φᵀμ is {rq:e} of |q̇'|");
        if f != Formulation::ReducedOde {
            assert!(
                max_lambda > 1e-3,
                "{f:?}: the constraint forces cannot all vanish under load: |λ| ≤ {max_lambda:e}"
            );
        }
    }
}
