//! The analytic IDA Jacobians ∂F/∂y + c_j ∂F/∂ẏ of both DAE forms against central finite
//! differences of the residual, at random (not necessarily consistent) states.
mod plant_common;

use fivebar_core::physics::{DriveTrain, Friction, RobotParams, Vec2};
use fivebar_core::plant::{DaeEquations, DaeForm};
use fivebar_core::sundials::DenseMut;
use fivebar_core_oracles::{DaeReference, OdeReference};
use plant_common::{drive_train_cases, gear_play, Lcg};

fn check(form: DaeForm, params: RobotParams) -> f64 {
    check_with(form, params, DriveTrain::default())
}

fn check_with(form: DaeForm, params: RobotParams, drive: DriveTrain) -> f64 {
    let mut eq = DaeEquations::new(params.theta(), params.geometry(), form).with_drive(&drive);
    let n = eq.len();
    let mut rng = Lcg(42 + n as u64);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        eq.u = Vec2::new(4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0);
        let mut y = vec![0.0; n];
        let mut yp = vec![0.0; n];
        for i in 0..n {
            y[i] = 4.0 * rng.next_f64() - 2.0;
            yp[i] = 6.0 * rng.next_f64() - 3.0;
        }
        let cj = 10f64.powf(1.0 + 4.0 * rng.next_f64());
        let mut data = vec![0.0; n * n];
        let mut jac = DenseMut::new(&mut data, n);
        eq.jacobian(cj, &y, &yp, &mut jac);
        let mut rp = vec![0.0; n];
        let mut rm = vec![0.0; n];
        for j in 0..n {
            // Combined direction: perturb y_j by e and ẏ_j by cj e (F(y + e, ẏ + cj e)).
            let e = 1e-6 * (1.0 + y[j].abs());
            let (mut yy, mut yyp) = (y.clone(), yp.clone());
            yy[j] += e;
            yyp[j] += cj * e;
            eq.residual(&yy, &yyp, &mut rp);
            yy[j] -= 2.0 * e;
            yyp[j] -= 2.0 * cj * e;
            eq.residual(&yy, &yyp, &mut rm);
            for i in 0..n {
                let fd = (rp[i] - rm[i]) / (2.0 * e);
                let an = jac.get(i, j);
                let scale = 1.0 + an.abs().max(fd.abs());
                let rel = (fd - an).abs() / scale;
                assert!(rel < 1e-6, "{form:?}: J[{i}][{j}] analytic {an} vs finite difference {fd} (cj = {cj})");
                worst = worst.max(rel);
            }
        }
    }
    worst
}

#[test]
fn ggl_jacobian_matches_finite_differences() {
    let w = check(DaeForm::Ggl, RobotParams::thesis());
    let wl = check(DaeForm::Ggl, RobotParams::thesis().with_load(0.1));
    println!("GGL: worst relative difference {w:.2e} (with 100 g load {wl:.2e})");
}

#[test]
fn index1_jacobian_matches_finite_differences() {
    let w = check(DaeForm::Index1, RobotParams::thesis());
    let wl = check(DaeForm::Index1, RobotParams::thesis().with_load(0.1));
    println!("index 1: worst relative difference {w:.2e} (with 100 g load {wl:.2e})");
}

/// With the drive train (friction on all joints with the Stribeck term; gear play wide enough
/// that the random motor-side states fall inside the play, into the contact onset and beyond).
#[test]
fn drive_train_jacobians_match_finite_differences() {
    let friction = Friction {
        coulomb: [0.1, 0.2, 0.01, 0.02],
        viscous: [0.05, 0.0, 0.002, 0.001],
        stribeck: [0.05, 0.1, 0.0, 0.01],
        stribeck_velocity: 0.5,
        velocity_scale: 0.2,
    };
    let gear = gear_play([1.0, 0.6]);
    for form in [DaeForm::Ggl, DaeForm::Index1] {
        for (name, drive) in drive_train_cases(friction, gear) {
            let w = check_with(form, RobotParams::thesis(), drive);
            println!("{form:?} with {name}: worst relative difference {w:.2e}");
        }
    }
}

/// The fused residual (shared trigonometry) equals the one assembled from the physics module.
#[test]
fn fused_residual_matches_physics_module() {
    for form in [DaeForm::Ggl, DaeForm::Index1] {
        let params = RobotParams::thesis().with_load(0.161);
        let n = form.len();
        let mut eq = DaeEquations::new(params.theta(), params.geometry(), form);
        let mut rng = Lcg(7);
        for _ in 0..200 {
            eq.u = Vec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5);
            let y: Vec<f64> = (0..n).map(|_| 6.0 * rng.next_f64() - 3.0).collect();
            let yp: Vec<f64> = (0..n).map(|_| 6.0 * rng.next_f64() - 3.0).collect();
            let (mut r1, mut r2) = (vec![0.0; n], vec![0.0; n]);
            eq.residual(&y, &yp, &mut r1);
            eq.residual_reference(&y, &yp, &mut r2);
            for i in 0..n {
                assert!(
                    (r1[i] - r2[i]).abs() <= 1e-12 * (1.0 + r2[i].abs()),
                    "{form:?} F[{i}]: {} vs {}",
                    r1[i],
                    r2[i]
                );
            }
        }
    }
}

/// The reduced ODE's fused right-hand side (σ without arctangents, shared trigonometry) equals
/// σ + `dynamics::reduced` + `reduced_acceleration` of the physics module.
#[test]
fn fused_reduced_derivative_matches_physics_module() {
    use fivebar_core::plant::OdeEquations;
    let params = RobotParams::thesis().with_load(0.1);
    let mut eq = OdeEquations::new(&params, 0.01, 1e-8, 1e-10);
    let mut rng = Lcg(11);
    let mut checked = 0;
    for _ in 0..2000 {
        eq.u = Vec2::new(4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0);
        let x = [
            std::f64::consts::FRAC_PI_2 + 2.0 * rng.next_f64() - 1.0,
            std::f64::consts::FRAC_PI_2 + 2.0 * rng.next_f64() - 1.0,
            6.0 * rng.next_f64() - 3.0,
            6.0 * rng.next_f64() - 3.0,
        ];
        match (eq.derivative(&x), eq.derivative_reference(&x)) {
            (Ok(a), Ok(b)) => {
                checked += 1;
                for i in 0..4 {
                    assert!((a[i] - b[i]).abs() <= 1e-10 * (1.0 + b[i].abs()), "x = {x:?}: {a:?} vs {b:?}");
                }
            }
            (Err(_), Err(_)) => {}
            (a, b) => panic!("x = {x:?}: fused {a:?} vs reference {b:?}"),
        }
    }
    assert!(checked > 1000, "only {checked} regular samples");
}

/// The relative difference between `solver` and the dense LU on the DAE Jacobian of `form` with
/// `drive` at a random consistent state near Configuration 1 (moving; with gear play the motor
/// sides across the play, its onset and the contact: |δ| up to 0.03 rad) and a random right-hand
/// side.
fn solver_vs_dense<B: fivebar_core::sundials::DirectSolver, const N: usize>(
    form: DaeForm,
    drive: DriveTrain,
    solver: &mut B,
    rng: &mut Lcg,
) -> f64 {
    use fivebar_core::sundials::{DirectSolver, FixedLu};
    let params = RobotParams::thesis();
    let mut eq = DaeEquations::new(params.theta(), params.geometry(), form).with_drive(&drive);
    eq.u = Vec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5);
    // A consistent state near Configuration 1, moving.
    let q = params.geometry().sigma(&Vec2::new(1.3 + 0.6 * rng.next_f64(), 1.3 + 0.6 * rng.next_f64())).unwrap();
    let v = params.geometry().rho(&q) * Vec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5);
    let mut y = vec![0.0; N];
    let mut yp = vec![0.0; N];
    y[..4].copy_from_slice(q.as_slice());
    y[4..8].copy_from_slice(v.as_slice());
    if eq.gear.is_some() {
        let m = form.len();
        for i in 0..2 {
            y[m + i] = q[i] + 0.06 * (rng.next_f64() - 0.5);
            y[m + 2 + i] = v[i] + rng.next_f64() - 0.5;
        }
    }
    eq.make_consistent(&mut y, &mut yp).unwrap();
    let cj = 10f64.powf(2.0 + 4.0 * rng.next_f64());
    let mut data = vec![0.0; N * N];
    eq.jacobian(cj, &y, &yp, &mut DenseMut::new(&mut data, N));
    let b: Vec<f64> = (0..N).map(|_| rng.next_f64() - 0.5).collect();
    let mut dense = FixedLu::<N>::default();
    assert!(dense.factor(&data));
    let mut xd = [0.0; N];
    xd.copy_from_slice(&b);
    dense.solve(&mut xd);
    assert!(DirectSolver::factor(solver, &data));
    let mut xb = b.clone();
    assert!(DirectSolver::solve(solver, &mut xb));
    let scale = xd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    xd.iter().zip(&xb).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max) / scale
}

/// The block-elimination linear solvers of the IDA Newton iteration solve systems with the
/// actual DAE Jacobians exactly (compared with the dense LU), without falling back.
#[test]
fn block_solvers_match_dense_lu_on_dae_jacobians() {
    use fivebar_core::plant::{GglBlockLu, Index1BlockLu};
    let mut rng = Lcg(3);
    let (mut g, mut i) = (GglBlockLu::default(), Index1BlockLu::default());
    let rigid = DriveTrain::default();
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        worst = worst.max(solver_vs_dense::<_, 12>(DaeForm::Ggl, rigid, &mut g, &mut rng));
        assert!(!g.used_dense());
        worst = worst.max(solver_vs_dense::<_, 10>(DaeForm::Index1, rigid, &mut i, &mut rng));
        assert!(!i.used_dense());
    }
    println!("block elimination vs dense LU: worst relative difference {worst:.2e}");
    assert!(worst < 1e-9);
}

/// With gear play the Newton matrices (16 / 14 unknowns) are solved by eliminating the motor-side
/// unknowns first and the rigid block elimination on the condensed matrix; against the dense LU
/// on the real Jacobians at consistent states (motor sides in contact, in the onset, in the play).
#[test]
fn gear_block_solvers_match_dense_lu_on_dae_jacobians() {
    use fivebar_core::plant::{GglGearLu, Index1GearLu};
    let gear = gear_play([0.03, 0.02]);
    let drive = DriveTrain { gear, ..DriveTrain::default() };
    let mut rng = Lcg(5);
    let (mut g, mut i) = (GglGearLu::default(), Index1GearLu::default());
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        worst = worst.max(solver_vs_dense::<_, 16>(DaeForm::Ggl, drive, &mut g, &mut rng));
        assert!(!g.rigid().used_dense(), "the condensed GGL matrix lost the block pattern");
        worst = worst.max(solver_vs_dense::<_, 14>(DaeForm::Index1, drive, &mut i, &mut rng));
        assert!(!i.rigid().used_dense(), "the condensed index-1 matrix lost the block pattern");
    }
    println!("gear play: motor elimination + block elimination vs dense LU: worst relative difference {worst:.2e}");
    assert!(worst < 1e-9, "{worst:e}");
}
