//! The velocity filter (5.1) starts from the reference's q̇_d(0): in the chapter-4 circle
//! (section 4.2.1 Case 1: ABS, r = 0.2 m, f = 0.2 Hz, c = 20, 20, 80, 80, Θ̂(0) of the simulations,
//! no quantization, no backlash compensation, no driver limit, τ = 0, and no computation delay:
//! the thesis's chapter-4 runs are continuous-time simulations) with the robot started on
//! the trajectory (q(0) = q_d(0), q̇(0) = q̇_d(0)), the torque of the first sample is within 10 %
//! of the steady-state peak torque (the largest |u| over the second period), whereas a filter
//! started at 0 commands a multiple of it.

use fivebar_core::control::laws::{LawKind, GAMMA, THETA0_SIMULATION};
use fivebar_core::control::sampled::{ControllerConfig, FilterStart, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, CONFIG1_Q};
use fivebar_core::plant::motor::{DcMotors, MotorConfig};
use fivebar_core::plant::{new_plant, PlantConfig};
use fivebar_core::sim::closed_loop::{run_sampled, Series};

fn chapter4_circle(filter_start: FilterStart, periods: f64) -> Series {
    let traj = Trajectory::circle(0.2, 0.2);
    let mut cfg = ControllerConfig::experiment_tracking(LawKind::AdaptiveBackstepping, traj);
    cfg.backstepping.c = [20.0, 20.0, 80.0, 80.0];
    cfg.adaptation.theta0 = THETA0_SIMULATION;
    cfg.adaptation.gamma = GAMMA;
    cfg.counts_per_rev = 0.0;
    cfg.backlash.on = false;
    cfg.motor.vmax = 1e6;
    cfg.tau = 0.0;
    cfg.computation_delay = 0;
    cfg.filter_start = filter_start;
    let mut ctl = SampledController::new(cfg).unwrap();
    let params = RobotParams::thesis();
    let (q0, qd0) = traj.initial_state(&params.geometry(), StartState::OnTrajectory, CONFIG1_Q).unwrap();
    let mut plant = new_plant(PlantConfig { params, ..Default::default() }, q0, qd0).unwrap();
    let mut motor = DcMotors::new(MotorConfig { constants: ctl.config.motor, ..Default::default() });
    let n = (periods * traj.nominal_duration() / ctl.config.ts).round() as usize;
    run_sampled(plant.as_mut(), &mut ctl, &mut motor, n).unwrap()
}

fn peak(s: &Series, t0: f64, t1: f64) -> f64 {
    s.rows.iter().filter(|r| r.t >= t0 && r.t < t1).map(|r| r.u[0].abs().max(r.u[1].abs())).fold(0.0, f64::max)
}

#[test]
fn first_sample_torque_is_within_ten_percent_of_the_steady_state_peak() {
    let period = 5.0;
    let on_ref = chapter4_circle(FilterStart { on_reference: true, v0: [0.0; 2] }, 2.0);
    let steady = peak(&on_ref, period, 2.0 * period);
    let first = on_ref.rows[0].u[0].abs().max(on_ref.rows[0].u[1].abs());
    let early = peak(&on_ref, 0.0, 0.1);
    // The same run with the filter started at 0 (the robot is nevertheless moving at q̇_d(0)).
    let zero = chapter4_circle(FilterStart { on_reference: false, v0: [0.0; 2] }, 0.1);
    let first_zero = zero.rows[0].u[0].abs().max(zero.rows[0].u[1].abs());
    println!(
        "chapter-4 circle: steady-state peak |u| {steady:.4} N.m; first sample |u| {first:.4} N.m (max over the first 0.1 s {early:.4}); filter started at 0: first sample |u| {first_zero:.4} N.m"
    );
    assert!(steady > 0.0 && steady.is_finite());
    assert!(first <= 1.1 * steady, "first-sample torque {first} N.m > 1.1 x steady-state peak {steady} N.m");
    assert!(first_zero > 1.1 * steady, "the zero start should exceed the bound: {first_zero} vs {steady}");
}
