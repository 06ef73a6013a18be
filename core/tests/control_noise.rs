//! Encoder noise of the sampled controller: Gaussian white noise of standard deviation σ added to
//! each measured angle before the quantization, seeded, part of the controller's state, and
//! absent (bit-identical outputs) when σ = 0.

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::noise::EncoderNoise;
use fivebar_core::control::sampled::{ControllerConfig, ControllerOutput, SampledController};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;

fn config(std: f64, seed: i32) -> ControllerConfig {
    let mut c = ControllerConfig::experiment_tracking(LawKind::AdaptiveBackstepping, Trajectory::circle(0.15, 0.1));
    c.encoder_noise = EncoderNoise { std, seed };
    c
}

/// A measurement sequence near the reference.
fn measurements(c: &ControllerConfig, n: usize) -> Vec<Vec2> {
    let traj = c.trajectory();
    (0..n)
        .map(|k| {
            let t = k as f64 * c.ts;
            traj.reference(&c.geometry(), t - 0.01).unwrap().q + Vec2::new(1e-3 * (37.0 * t).sin(), 0.0)
        })
        .collect()
}

fn run(ctl: &mut SampledController, meas: &[Vec2]) -> Vec<ControllerOutput> {
    meas.iter().map(|q| ctl.sample(*q)).collect()
}

fn bits(o: &[ControllerOutput]) -> Vec<u64> {
    o.iter().flat_map(|x| x.va.iter().chain(&x.u).chain(&x.q_meas).chain(&x.qdot_est).map(|v| v.to_bits())).collect()
}

/// Sample mean, standard deviation, lag-1 autocorrelation, the correlation between the joints and
/// the fraction within one σ of the noise the controller saw (no quantization, no delay: q_meas of
/// sample k is the measurement plus this sample's noise).
#[test]
fn noise_has_the_statistics_of_white_gaussian_noise() {
    let sigma = 2.0e-3;
    let n = 40_000;
    let mut c = config(sigma, 12345);
    c.counts_per_rev = 0.0;
    c.computation_delay = 0;
    let q0 = c.trajectory().reference(&c.geometry(), 0.0).unwrap().q;
    let mut ctl = SampledController::new(c).unwrap();
    let e: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            let o = ctl.sample(q0);
            [o.q_meas[0] - q0[0], o.q_meas[1] - q0[1]]
        })
        .collect();
    let nf = n as f64;
    // Bounds: 5 standard errors of each estimator for independent N(0, σ²) samples.
    let (se_mean, se_std, se_corr) = (sigma / nf.sqrt(), sigma / (2.0 * nf).sqrt(), 1.0 / nf.sqrt());
    for j in 0..2 {
        let mean = e.iter().map(|x| x[j]).sum::<f64>() / nf;
        let var = e.iter().map(|x| (x[j] - mean).powi(2)).sum::<f64>() / (nf - 1.0);
        let std = var.sqrt();
        assert!(mean.abs() < 5.0 * se_mean, "joint {j}: mean {mean:e} (bound {:e})", 5.0 * se_mean);
        assert!((std - sigma).abs() < 5.0 * se_std, "joint {j}: std {std:e} vs {sigma:e}");
        let lag1 = e.windows(2).map(|w| (w[0][j] - mean) * (w[1][j] - mean)).sum::<f64>() / ((nf - 1.0) * var);
        assert!(lag1.abs() < 5.0 * se_corr, "joint {j}: lag-1 autocorrelation {lag1}");
        // P(|z| < 1) = 0.682689 for a normal variable; binomial standard error.
        let p = 0.682_689_492;
        let inside = e.iter().filter(|x| x[j].abs() < sigma).count() as f64 / nf;
        assert!((inside - p).abs() < 5.0 * (p * (1.0 - p) / nf).sqrt(), "joint {j}: fraction within 1 sigma {inside}");
    }
    let cross = e.iter().map(|x| x[0] * x[1]).sum::<f64>() / (nf * sigma * sigma);
    assert!(cross.abs() < 5.0 * se_corr, "correlation between the joints {cross}");
}

#[test]
fn same_seed_same_signals_other_seed_other_signals() {
    let meas = measurements(&config(0.0, 0), 2000);
    let a = bits(&run(&mut SampledController::new(config(1e-4, 7)).unwrap(), &meas));
    let b = bits(&run(&mut SampledController::new(config(1e-4, 7)).unwrap(), &meas));
    let c = bits(&run(&mut SampledController::new(config(1e-4, 8)).unwrap(), &meas));
    assert!(a == b, "the same seed gave different signals");
    assert!(a != c, "seeds 7 and 8 gave the same signals");
    // reset restarts the sequence
    let mut ctl = SampledController::new(config(1e-4, 7)).unwrap();
    run(&mut ctl, &meas[..300]);
    ctl.reset();
    assert!(bits(&run(&mut ctl, &meas)) == a, "reset does not restart the noise sequence");
}

#[test]
fn noise_off_is_bit_identical_to_the_default_controller() {
    let meas = measurements(&config(0.0, 0), 3000);
    let default = ControllerConfig::experiment_tracking(LawKind::AdaptiveBackstepping, Trajectory::circle(0.15, 0.1));
    let reference = bits(&run(&mut SampledController::new(default).unwrap(), &meas));
    // std = 0 with any seed draws nothing
    let off = bits(&run(&mut SampledController::new(config(0.0, 99)).unwrap(), &meas));
    assert!(off == reference, "encoder_noise = 0 changed the outputs");
    let on = bits(&run(&mut SampledController::new(config(1e-4, 99)).unwrap(), &meas));
    assert!(on != reference, "encoder_noise = 1e-4 rad changed nothing");
}

#[test]
fn a_cloned_controller_continues_the_same_noise_sequence() {
    let meas = measurements(&config(0.0, 0), 1000);
    let mut ctl = SampledController::new(config(3e-4, 21)).unwrap();
    run(&mut ctl, &meas[..400]);
    let mut copy = ctl.clone();
    assert!(bits(&run(&mut ctl, &meas[400..])) == bits(&run(&mut copy, &meas[400..])));
}

#[test]
fn bad_noise_settings_are_refused_with_their_name() {
    for (std, seed, name) in [(-1e-3, 0, "encoder_noise"), (f64::NAN, 0, "encoder_noise"), (1e-3, -4, "noise_seed")] {
        let e = SampledController::new(config(std, seed)).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}
