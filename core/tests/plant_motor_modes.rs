//! The motor's output modes: `State` reports the armature current of the state at the
//! communication point, so its output does not depend on the inputs present there; for L = 0 the
//! output after a step is the `Direct` output (5.2) of the inputs held over that step, and for
//! L > 0 the exact current of L di/dt = Va - R i - Ke G w. The `Direct` default is (5.2).

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors, MotorConfig, MotorOutputMode};

fn motors(mode: MotorOutputMode, inductance: f64) -> DcMotors {
    DcMotors::new(MotorConfig {
        output_mode: mode,
        inductance,
        viscous: [0.01, 0.02],
        coulomb: [0.05, 0.03],
        coulomb_smoothing: 0.1,
        backlash: true,
        ..Default::default()
    })
}

#[test]
fn state_mode_reports_the_current_of_the_state() {
    let inputs = [
        (Vec2::new(3.0, -2.0), Vec2::new(0.4, -0.1)),
        (Vec2::new(-5.0, 1.0), Vec2::new(-0.2, 0.3)),
        (Vec2::new(20.0, 0.2), Vec2::new(0.0, 0.05)),
    ];
    let h = 0.8e-3;
    let mut direct = motors(MotorOutputMode::Direct, 0.0);
    let mut state = motors(MotorOutputMode::State, 0.0);
    direct.initialize(inputs[0].0, inputs[0].1);
    state.initialize(inputs[0].0, inputs[0].1);
    // at initialization both report (5.2) of the initialization's inputs
    assert_eq!(state.output(Vec2::new(9.0, 9.0), Vec2::new(1.0, 1.0)), direct.output(inputs[0].0, inputs[0].1));
    for w in inputs.windows(2) {
        let (held, next) = (w[0], w[1]);
        let expected = direct.output(held.0, held.1);
        direct.step(held.0, held.1, h);
        state.step(held.0, held.1, h);
        // after the step: the output of the inputs held over it, whatever the inputs now
        for now in [next, (Vec2::zeros(), Vec2::zeros())] {
            assert_eq!(state.output(now.0, now.1), expected);
        }
        assert!(expected.tau.norm() > 0.1);
    }
    // L > 0: the exact exponential approach to i_inf over each step
    let (l, r) = (2e-4, 0.64);
    let mut m = motors(MotorOutputMode::State, l);
    m.initialize(Vec2::zeros(), Vec2::zeros());
    let (va, w) = (Vec2::new(4.0, -3.0), Vec2::new(0.3, 0.1));
    let i_inf = motors(MotorOutputMode::Direct, 0.0).output(va, w).i;
    for k in 1..=5 {
        m.step(va, w, h);
        let want = i_inf * (1.0 - (-r * h * k as f64 / l).exp());
        assert!((m.output(Vec2::zeros(), Vec2::zeros()).i - want).norm() < 1e-12 * (1.0 + want.norm()), "k = {k}");
    }
}
