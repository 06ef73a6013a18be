//! Fixed-work driver for profiling (callgrind, perf): `step_cost --formulation ggl|index1|ode
//! --steps N [--state moderate|fast] [--drive rigid|friction|backlash|both] [--velocity-scale ω_s]`
//! performs that many restore + 0.8 ms steps with
//! constant torque from the state of the benchmark (benches/plant_step.rs) and prints the
//! integrator work per step. The drive train (docs/model.md, "Drive train"): friction on all
//! four joints (Coulomb 0.1 / 0.01 N·m, viscous 0.05 / 0.001 N·m·s/rad, Stribeck 0.05 N·m on
//! joints 1, 2; regularisation width ω_s, default 0.01 rad/s), gear play of 1.5° and 1° with the
//! default stiffness, damping and motor inertias.
use fivebar_core::physics::{DriveTrain, Vec2, CONFIG1_Q};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig};

#[path = "common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::opt("--formulation", "ggl|index1|ode", "plant formulation (default ggl)"),
    args::opt("--steps", "N", "restore + step iterations (default 20000)"),
    args::opt("--state", "moderate|fast", "the benchmark state (default moderate)"),
    args::opt("--drive", "rigid|friction|backlash|both", "drive-train options (default rigid)"),
    args::opt("--velocity-scale", "W", "friction regularisation width w_s (rad/s, default 0.01)"),
];

const H: f64 = 0.8e-3;

/// The benchmark states: "moderate" is Configuration 1 after 0.4 s of armature voltages
/// (2 sin πt, 2 cos πt) V through the motor model (5.2) (joint rates up to 1.2 rad/s; the back EMF
/// of the motor-side rate, which is the joint rate without gear play), with the
/// torque of that instant; "fast" is 0.2 s of u = (1.6, -1.2) N·m from rest (passive joints at
/// 11 rad/s).
pub fn bench_state(p: &mut dyn Plant, which: &str) -> Vec2 {
    if which == "fast" {
        let u = Vec2::new(1.6, -1.2);
        for _ in 0..250 {
            p.step(u, H).unwrap();
        }
        return u;
    }
    let motor = |va: Vec2, w: Vec2| (va - w * (0.02282 * 99.0)) * (99.0 * 0.02282 / 0.640);
    let mut u = Vec2::zeros();
    for _ in 0..500 {
        let o = p.output();
        let th = std::f64::consts::PI * o.t;
        u = motor(Vec2::new(2.0 * th.sin(), 2.0 * th.cos()), o.motor_qd);
        p.step(u, H).unwrap();
    }
    u
}

fn main() {
    let cli = args::parse("step_cost", "Fixed-work driver for profiling the plant step (callgrind, perf).", OPTS);
    let f = cli
        .choice(
            "--formulation",
            &[("ggl", Formulation::Ggl), ("index1", Formulation::Index1), ("ode", Formulation::ReducedOde)],
        )
        .unwrap_or(Formulation::Ggl);
    let n: usize = cli.get_or("--steps", 20000);
    let which = cli.choice("--state", &[("moderate", "moderate"), ("fast", "fast")]).unwrap_or("moderate");
    let mut drive = DriveTrain::default();
    let which_drive = cli
        .choice("--drive", &[("rigid", "rigid"), ("friction", "friction"), ("backlash", "backlash"), ("both", "both")])
        .unwrap_or("rigid");
    if matches!(which_drive, "friction" | "both") {
        let fr = &mut drive.friction;
        fr.coulomb = [0.1, 0.1, 0.01, 0.01];
        fr.viscous = [0.05, 0.05, 0.001, 0.001];
        fr.stribeck = [0.05, 0.05, 0.0, 0.0];
    }
    if matches!(which_drive, "backlash" | "both") {
        drive.gear.backlash = [1.5f64.to_radians(), 1.0f64.to_radians()];
    }
    if let Some(ws) = cli.get("--velocity-scale") {
        drive.friction.velocity_scale = ws;
    }
    let cfg = PlantConfig { formulation: f, drive, ..PlantConfig::default() };
    let mut p = new_plant(cfg, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros()).unwrap();
    let u = bench_state(p.as_mut(), which);
    let snap = p.snapshot();
    let s0 = p.stats();
    let t = std::time::Instant::now();
    for _ in 0..n {
        p.restore(&snap).unwrap();
        p.step(u, H).unwrap();
    }
    let el = t.elapsed().as_secs_f64() * 1e6 / n as f64;
    let s1 = p.stats();
    println!(
        "{f:?} ({which}, {which_drive}): {el:.2} us/step (wall), steps {:.2} res {:.2} jac {:.2}",
        (s1.steps - s0.steps) as f64 / n as f64,
        (s1.rhs_evals - s0.rhs_evals) as f64 / n as f64,
        (s1.jac_evals - s0.jac_evals) as f64 / n as f64
    );
}
