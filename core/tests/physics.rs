//! Physics tests: Θ_n, the load mapping, the structure of D', C', g' and of the
//! reduced D, C, g, the regressors (2.17), and inverse/forward kinematics.

use fivebar_core::physics::dynamics::*;
use fivebar_core::physics::*;

/// Deterministic pseudo-random numbers in [0, 1) (splitmix64), so failures are reproducible.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn params() -> RobotParams {
    RobotParams::thesis()
}

/// Random assembled, regular configurations near the region of interest and random rates.
fn samples(n: usize) -> Vec<(Vec4, Vec4, Vec2)> {
    let p = params();
    let g = p.geometry();
    let mut rng = Rng(42);
    let mut out = Vec::new();
    while out.len() < n {
        let q = Vec2::new(rng.range(0.9, 2.8), rng.range(0.3, 2.4));
        let Ok(qp) = g.sigma(&q) else { continue };
        if g.singularity(&qp).abs() < 0.2 {
            continue;
        }
        let qdot = Vec2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let qpd = g.rho(&qp) * qdot;
        out.push((qp, qpd, qdot));
    }
    out
}

#[test]
fn theta_nominal_equals_printed_2_18() {
    // (2.18), printed to 4 decimals.
    let printed = [0.0804, 0.0804, 0.0232, 0.0232, 0.0280, 0.0280, 1.7894, 1.7894, 0.5975, 0.5975];
    let theta = params().theta();
    for (i, &v) in printed.iter().enumerate() {
        let rounded = (theta[i] * 1e4).round() / 1e4;
        assert!((rounded - v).abs() < 1e-12, "θ{} = {} rounds to {} but (2.18) prints {}", i + 1, theta[i], rounded, v);
    }
}

#[test]
fn load_mapping_equals_point_mass_energy() {
    // The energy of the loaded robot minus that of the unloaded one must equal the kinetic and
    // potential energy of a point mass moving with the end effector, computed from its position
    // and velocity directly.
    let m_l = 0.261;
    let p0 = params();
    let p1 = params().with_load(m_l);
    let g = p0.geometry();
    for (qp, qpd, _) in samples(50) {
        let ee = g.end_effector(&qp);
        let v = g.end_effector_velocity(&qp, &qpd);
        let t_point = 0.5 * m_l * v.norm_squared();
        let v_point = m_l * p0.g * ee[1];
        let dt = kinetic_energy(&p1.theta(), &qp, &qpd) - kinetic_energy(&p0.theta(), &qp, &qpd);
        let dv = potential_energy(&p1.theta(), &qp) - potential_energy(&p0.theta(), &qp);
        assert!((dt - t_point).abs() < 1e-12 * (1.0 + t_point), "kinetic: {dt} vs {t_point}");
        assert!((dv - v_point).abs() < 1e-12 * (1.0 + v_point.abs()), "potential: {dv} vs {v_point}");
        // The end effector computed along arm 2 is the same point (φ = 0).
        assert!(g.phi(&qp).norm() < 1e-12);
    }
}

/// Numerical partial derivative of D' with respect to q'_i.
fn d_prime_partial(theta: &Theta, qp: &Vec4, i: usize) -> Mat4 {
    let h = 1e-6;
    let mut a = *qp;
    let mut b = *qp;
    a[i] += h;
    b[i] -= h;
    (d_prime(theta, &a) - d_prime(theta, &b)) / (2.0 * h)
}

#[test]
fn d_prime_symmetric_positive_definite() {
    let theta = params().theta();
    let mut rng = Rng(7);
    for _ in 0..200 {
        let qp = Vec4::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let d = d_prime(&theta, &qp);
        assert!((d - d.transpose()).norm() < 1e-15);
        assert!(d.cholesky().is_some(), "D' not positive definite at {qp:?}");
        let eig = d.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0);
    }
}

#[test]
fn c_prime_is_christoffel_form_and_d_dot_minus_2c_skew() {
    let theta = params().theta();
    let mut rng = Rng(11);
    for _ in 0..100 {
        let qp = Vec4::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let qpd = Vec4::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let dd: [Mat4; 4] = std::array::from_fn(|i| d_prime_partial(&theta, &qp, i));
        // c_kj = Σ_i ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j - ∂d_ij/∂q_k) q̇_i
        let mut chr = Mat4::zeros();
        for k in 0..4 {
            for j in 0..4 {
                chr[(k, j)] = (0..4).map(|i| 0.5 * (dd[i][(k, j)] + dd[j][(k, i)] - dd[k][(i, j)]) * qpd[i]).sum();
            }
        }
        let c = c_prime(&theta, &qp, &qpd);
        assert!((c - chr).norm() < 1e-8, "C' differs from the Christoffel form:\n{c}\n{chr}");
        let d_dot: Mat4 = (0..4).map(|i| dd[i] * qpd[i]).fold(Mat4::zeros(), |a, b| a + b);
        let n = d_dot - 2.0 * c;
        assert!((n + n.transpose()).norm() < 1e-8, "Ḋ' - 2C' not skew symmetric");
    }
}

#[test]
fn g_prime_is_gradient_of_potential() {
    let theta = params().theta();
    let mut rng = Rng(13);
    for _ in 0..100 {
        let qp = Vec4::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let g = g_prime(&theta, &qp);
        for i in 0..4 {
            let h = 1e-6;
            let mut a = qp;
            let mut b = qp;
            a[i] += h;
            b[i] -= h;
            let num = (potential_energy(&theta, &a) - potential_energy(&theta, &b)) / (2.0 * h);
            assert!((num - g[i]).abs() < 1e-8, "g'[{i}] = {} but ∂V/∂q'{} = {}", g[i], i + 1, num);
        }
    }
}

#[test]
fn rho_spans_the_constraint_null_space_and_rho_dot_is_its_derivative() {
    let p = params();
    let g = p.geometry();
    for (qp, qpd, qdot) in samples(100) {
        let rho = g.rho(&qp);
        assert!((g.phi_q(&qp) * rho).norm() < 1e-12);
        assert_eq!(rho.fixed_view::<2, 2>(0, 0).into_owned(), Mat2::identity());
        // ρ̇ by central differences along the motion q'(t) = σ(q + t q̇).
        let h = 1e-6;
        let q = qp.fixed_rows::<2>(0).into_owned();
        let qa = g.sigma(&(q + h * qdot)).unwrap();
        let qb = g.sigma(&(q - h * qdot)).unwrap();
        let num = (g.rho(&qa) - g.rho(&qb)) / (2.0 * h);
        let (_, rho_dot) = g.rho_and_rho_dot(&qp, &qpd);
        assert!((num - rho_dot).norm() < 1e-6 * (1.0 + rho_dot.norm()), "ρ̇ mismatch\n{num}\n{rho_dot}");
        // Φ̇_q' by differences too.
        let pd_num = (g.phi_q(&qa) - g.phi_q(&qb)) / (2.0 * h);
        assert!((pd_num - g.phi_q_dot(&qp, &qpd)).norm() < 1e-6);
    }
}

#[test]
fn reduced_model_structure() {
    let p = params();
    let g = p.geometry();
    let theta = p.theta();
    for (qp, _, qdot) in samples(100) {
        let r = reduced(&g, &theta, &qp, &qdot);
        // D symmetric positive definite.
        assert!((r.d - r.d.transpose()).norm() < 1e-14);
        assert!(r.d.cholesky().is_some());
        // Ḋ by differences along q(t) = q + t q̇ on the manifold, then Ḋ - 2C skew.
        let h = 1e-6;
        let q = qp.fixed_rows::<2>(0).into_owned();
        let da = reduced(&g, &theta, &g.sigma(&(q + h * qdot)).unwrap(), &qdot).d;
        let db = reduced(&g, &theta, &g.sigma(&(q - h * qdot)).unwrap(), &qdot).d;
        let d_dot = (da - db) / (2.0 * h);
        let n = d_dot - 2.0 * r.c;
        assert!((n + n.transpose()).norm() < 1e-6 * (1.0 + r.c.norm()), "Ḋ - 2C not skew:\n{n}");
        // C q̇ equals the Christoffel terms of the Lagrangian ½ q̇ᵀ D(σ(q)) q̇ in q.
        let dq: [Mat2; 2] = std::array::from_fn(|i| {
            let mut e = Vec2::zeros();
            e[i] = h;
            let a = reduced(&g, &theta, &g.sigma(&(q + e)).unwrap(), &qdot).d;
            let b = reduced(&g, &theta, &g.sigma(&(q - e)).unwrap(), &qdot).d;
            (a - b) / (2.0 * h)
        });
        let mut chr = Vec2::zeros();
        for k in 0..2 {
            for i in 0..2 {
                for j in 0..2 {
                    chr[k] += 0.5 * (dq[i][(k, j)] + dq[j][(k, i)] - dq[k][(i, j)]) * qdot[i] * qdot[j];
                }
            }
        }
        assert!((r.c * qdot - chr).norm() < 1e-6 * (1.0 + chr.norm()), "C q̇ = {} vs Christoffel {}", r.c * qdot, chr);
        // g = ∂V(σ(q))/∂q.
        for i in 0..2 {
            let mut e = Vec2::zeros();
            e[i] = h;
            let va = potential_energy(&theta, &g.sigma(&(q + e)).unwrap());
            let vb = potential_energy(&theta, &g.sigma(&(q - e)).unwrap());
            assert!(((va - vb) / (2.0 * h) - r.g[i]).abs() < 1e-7);
        }
        // Reduced dynamics reproduce the full DAE: q̈' = ρ q̈ + ρ̇ q̇ satisfies (2.1) with some λ,
        // i.e. ρᵀ(D' q̈' + C' q̇' + g' - u') = 0.
        let u = Vec2::new(0.3, -0.2);
        let qdd = reduced_acceleration(&r, &qdot, &u);
        let qpdd = r.rho * qdd + r.rho_dot * qdot;
        let up = Vec4::new(u[0], u[1], 0.0, 0.0);
        let resid = d_prime(&theta, &qp) * qpdd + c_prime(&theta, &qp, &r.qpd) * r.qpd + g_prime(&theta, &qp) - up;
        assert!((r.rho.transpose() * resid).norm() < 1e-10);
        // The acceleration is consistent with the constraints: Φ_q' q̈' + Φ̇_q' q̇' = 0.
        assert!((g.phi_q(&qp) * qpdd + g.phi_q_dot(&qp, &r.qpd) * r.qpd).norm() < 1e-10);
    }
}

#[test]
fn regressors_reproduce_d_c_g_and_printed_entries() {
    let p = params().with_load(0.1);
    let g = p.geometry();
    let theta = p.theta();
    for (qp, _, qdot) in samples(100) {
        let r = reduced(&g, &theta, &qp, &qdot);
        let reg = Regressor::new(&qp, &r.qpd, &r.rho, &r.rho_dot);
        assert!((reg.d_matrix(&theta) - r.d).norm() < 1e-12);
        assert!((reg.c_matrix(&theta) - r.c).norm() < 1e-12);
        assert!((reg.g_vector(&theta) - r.g).norm() < 1e-12);
        // The printed entries of section 2.1 (D_o, C_o, g_o), all others zero.
        let (r31, r32, r41, r42) = (r.rho[(2, 0)], r.rho[(2, 1)], r.rho[(3, 0)], r.rho[(3, 1)]);
        let (p31, p32, p41, p42) = (r.rho_dot[(2, 0)], r.rho_dot[(2, 1)], r.rho_dot[(3, 0)], r.rho_dot[(3, 1)]);
        let (w1, w2, w3, w4) = (r.qpd[0], r.qpd[1], r.qpd[2], r.qpd[3]);
        let (s3, c3, s4, c4) = (qp[2].sin(), qp[2].cos(), qp[3].sin(), qp[3].cos());
        let (c1, c2, c13, c24) = (qp[0].cos(), qp[1].cos(), (qp[0] + qp[2]).cos(), (qp[1] + qp[3]).cos());
        let mut d = [[Theta::zeros(); 2]; 2];
        let mut c = [[Theta::zeros(); 2]; 2];
        let mut gg = [Theta::zeros(); 2];
        d[0][0][0] = 1.0;
        d[0][0][2] = (1.0 + r31).powi(2);
        d[0][0][3] = r41 * r41;
        d[0][0][4] = 2.0 * (1.0 + r31) * c3;
        for (j, k) in [(0, 1), (1, 0)] {
            d[j][k][2] = (1.0 + r31) * r32;
            d[j][k][3] = (1.0 + r42) * r41;
            d[j][k][4] = r32 * c3;
            d[j][k][5] = r41 * c4;
        }
        d[1][1][1] = 1.0;
        d[1][1][2] = r32 * r32;
        d[1][1][3] = (1.0 + r42).powi(2);
        d[1][1][5] = 2.0 * (1.0 + r42) * c4;
        c[0][0][2] = (1.0 + r31) * p31;
        c[0][0][3] = r41 * p41;
        c[0][0][4] = p31 * c3 - (1.0 + r31) * w3 * s3;
        c[0][1][2] = (1.0 + r31) * p32;
        c[0][1][3] = r41 * p42;
        c[0][1][4] = p32 * c3 - (w1 + w3) * r32 * s3;
        c[0][1][5] = r41 * w2 * s4;
        c[1][0][2] = r32 * p31;
        c[1][0][3] = (1.0 + r42) * p41;
        c[1][0][4] = r32 * w1 * s3;
        c[1][0][5] = p41 * c4 - (w2 + w4) * r41 * s4;
        c[1][1][2] = r32 * p32;
        c[1][1][3] = (1.0 + r42) * p42;
        c[1][1][5] = p42 * c4 - (1.0 + r42) * w4 * s4;
        gg[0][6] = c1;
        gg[0][8] = (1.0 + r31) * c13;
        gg[0][9] = r41 * c24;
        gg[1][7] = c2;
        gg[1][8] = r32 * c13;
        gg[1][9] = (1.0 + r42) * c24;
        for j in 0..2 {
            for k in 0..2 {
                assert!((d[j][k] - reg.d[j][k]).norm() < 1e-12, "D_o{}{} differs from print", j + 1, k + 1);
                assert!((c[j][k] - reg.c[j][k]).norm() < 1e-12, "C_o{}{} differs from print", j + 1, k + 1);
            }
            assert!((gg[j] - reg.g[j]).norm() < 1e-12, "g_o{} differs from print", j + 1);
        }
    }
}

#[test]
fn configuration_1_assembles_exactly() {
    let p = params();
    let g = p.geometry();
    let qp = g.sigma(&Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1])).unwrap();
    assert!(g.phi(&qp).norm() < 1e-15, "φ = {}", g.phi(&qp));
    // Symmetric robot: q4 = -q3, end effector on the axis of symmetry.
    assert!((qp[2] + qp[3]).abs() < 1e-14);
    let ee = g.end_effector(&qp);
    assert!(ee[0].abs() < 1e-15);
    // Independent closed form: the elbows are at (∓c/2, a1), the tip at height a1 + √(a3² - (c/2)²).
    let [a1, _, a3, _] = p.a;
    let h = (a3 * a3 - 0.25 * p.c * p.c).sqrt();
    assert!((ee[1] - (a1 + h)).abs() < 1e-14);
    let q3 = (h.atan2(0.5 * p.c)) - std::f64::consts::FRAC_PI_2;
    assert!((qp[2] - q3).abs() < 1e-14);
    // The printed -27° is rounded: the exact value is about -27.4°.
    assert!((qp[2].to_degrees() + 27.0).abs() < 0.5 && (qp[2].to_degrees() + 27.0).abs() > 0.1);
    assert!(g.singularity(&qp) < -0.5);
}

#[test]
fn configuration_2_has_arm_2_in_the_other_working_mode() {
    let g = params().geometry();
    let qp = g.sigma(&Vec2::new(CONFIG2_Q[0], CONFIG2_Q[1])).unwrap();
    assert!(g.phi(&qp).norm() < 1e-14);
    assert!((qp[2].to_degrees() + 96.0).abs() < 0.5, "q3 = {}°", qp[2].to_degrees());
    assert!((qp[3].to_degrees() + 55.0).abs() < 0.5, "q4 = {}°", qp[3].to_degrees());
    // The printed q4 = +55° does not close the loop.
    let printed = Vec4::new(qp[0], qp[1], qp[2], 55f64.to_radians());
    assert!(g.phi(&printed).norm() > 0.1);
}

#[test]
fn inverse_then_forward_kinematics_round_trip() {
    let g = params().geometry();
    let mut n = 0;
    // Region of interest: the disk of the largest circle of chapters 4-5 (centre (0, 0.65),
    // r = 0.2 m, which contains the smaller ones and the square) and the line of 4.2.2.
    let mut points = vec![(0.0, 0.65)];
    for i in 1..=4 {
        for k in 0..24 {
            let (rad, ang) = (0.05 * i as f64, k as f64 * std::f64::consts::PI / 12.0);
            points.push((rad * ang.cos(), 0.65 + rad * ang.sin()));
        }
    }
    for i in 0..=12 {
        points.push((-0.312 + 0.05 * i as f64, 0.7));
    }
    for (x, y) in points {
        let qp = g.inverse_kinematics(x, y, WorkingMode::CONFIG1).unwrap();
        let ee = g.end_effector(&qp);
        assert!((ee - Vec2::new(x, y)).norm() < 1e-13, "IK misses ({x}, {y}): {ee}");
        assert!(g.phi(&qp).norm() < 1e-13);
        let s = g.sigma(&qp.fixed_rows::<2>(0).into_owned()).unwrap();
        assert!((s - qp).norm() < 1e-10, "σ(IK(x, y)) != IK(x, y) at ({x}, {y}): {s} vs {qp}");
        assert!(qp[2] < 0.0 && qp[3] > 0.0);
        assert!(g.singularity(&qp).abs() > 0.1);
        n += 1;
    }
    assert!(n >= 100);
}

#[test]
fn kinematic_errors_name_the_point_and_the_measure() {
    let g = params().geometry();
    let e = g.inverse_kinematics(0.0, 2.0, WorkingMode::CONFIG1).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("unreachable") && msg.contains("2.000000"), "{msg}");
    let e = g.sigma(&Vec2::new(-1.5, 0.0)).unwrap_err();
    assert!(matches!(e, KinematicsError::NotAssemblable { .. }), "{e}");
    let qp = Vec4::new(1.0, 1.0, 0.3, 0.3);
    let e = g.check_regular(&qp, 1e-3).unwrap_err();
    assert!(e.to_string().contains("singular"), "{e}");
    assert!(g.check_regular(&g.sigma(&Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1])).unwrap(), 1e-3).is_ok());
    let bad = RobotParams { c: 2.0, ..RobotParams::thesis() };
    assert!(bad.validate().unwrap_err().to_string().contains("c = 2"));
    let bad = RobotParams { m: [0.195, -1.0, 0.2538, 0.2538], ..RobotParams::thesis() };
    assert!(bad.validate().unwrap_err().to_string().contains("m2"));
}
