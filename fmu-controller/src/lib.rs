//! The four controller FMUs, one per control law, in one shared library (fmi2Instantiate picks
//! the law by GUID; the packaging copies the library under each modelIdentifier):
//! `AdaptiveBackstepping`, `Backstepping`, `AdaptivePD`, `PD`.
//!
//! Each wraps `fivebar_core::control::sampled::SampledController`, the chapter-5 controller
//! (sampling at Ts, encoder quantization, velocity filter (5.1), torque → voltage by inverting
//! (5.2), backlash compensation, the ±Vmax limit).
//!
//! Sampling and communication steps: sample k happens at t_k = t_start + k Ts (computed by
//! multiplication, never accumulated). At a communication point t with a sample due (|t_k - t| ≤
//! 1e-6 Ts), the outputs are those of sample k computed from the inputs q1, q2 present at t
//! (direct feedthrough: set q1, q2, then read Va1, Va2). `fmi2DoStep(t, h)` commits every sample
//! with t_k in [t, t + h) using the inputs held over the step (zero-order hold of the
//! measurement); a sample falling on t + h is left to the next communication point, where new
//! inputs arrive. With h = Ts (the intended use) each step commits exactly one sample. With
//! h = n Ts the n - 1 inner samples see the held measurement (the velocity filter then decays);
//! with a non-multiple h the samples inside the step are taken at their own times t_k and the
//! outputs after the step are those of the last committed sample (held), unless a sample is due
//! exactly at t + h. A step that would need more than 10^7 samples is refused.

use std::marker::PhantomData;
use std::sync::OnceLock;

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, ControllerOutput, SampledController};
use fivebar_core::physics::Vec2;
use fivebar_fmi2::{Experiment, Model, ModelError, ModelSpec, Values};
use model_description::{CoSimFlags, DefaultExperiment, ModelInfo, Start, Variable};

/// Most samples one communication step may take.
pub const MAX_SAMPLES_PER_STEP: f64 = 1e7;
/// A step spanning more samples than this is taken with a logged warning (and fmi2Warning).
pub const LONG_STEP_SAMPLES: f64 = 1e5;
/// |gain| bound of c, kp, kv, gamma, gamma_pd (section 5.3 uses at most 1600).
pub const GAIN_BOUND: f64 = 1e6;
/// |theta| bound of the lumped parameters Theta (section 2.1; each is a sum of m l^2 and I terms,
/// at most about 4 x 100 kg x (10 m)^2 with the mass and length ranges of ParallelRobot).
pub const THETA_BOUND: f64 = 1e5;

/// A control law as a type (one FMU each).
pub trait Law: Send + 'static {
    const KIND: LawKind;
    const IDENTIFIER: &'static str;
    const DESCRIPTION: &'static str;
    fn spec() -> &'static ModelSpec;
}

macro_rules! law {
    ($t:ident, $kind:expr, $id:expr, $desc:expr) => {
        pub struct $t;
        impl Law for $t {
            const KIND: LawKind = $kind;
            const IDENTIFIER: &'static str = $id;
            const DESCRIPTION: &'static str = $desc;
            fn spec() -> &'static ModelSpec {
                static SPEC: OnceLock<ModelSpec> = OnceLock::new();
                SPEC.get_or_init(|| ModelSpec::new(table(Self::KIND, Self::IDENTIFIER, Self::DESCRIPTION)))
            }
        }
    };
}
law!(
    Abs,
    LawKind::AdaptiveBackstepping,
    "AdaptiveBackstepping",
    "Adaptive backstepping (ABS) controller of the five-bar robot: set point (3.1.1) and tracking (4.1.1) laws, sampled as in chapter 5"
);
law!(
    Bs,
    LawKind::Backstepping,
    "Backstepping",
    "Backstepping (BS) controller with a nominal Theta (the non-adaptive law of chapter 5), sampled as in chapter 5"
);
law!(
    Apd,
    LawKind::AdaptivePd,
    "AdaptivePD",
    "Adaptive PD (APD) controller with compensation terms: set point (3.1.2) and tracking (4.1.2) laws, sampled as in chapter 5"
);
law!(
    Pd,
    LawKind::Pd,
    "PD",
    "PD controller with gravity, Coriolis and centrifugal compensation from a nominal Theta (chapter 5), sampled as in chapter 5"
);

/// Real variables of every law, in value-reference order; the law-dependent vectors follow.
mod vr {
    fivebar_fmi2::vrs!(
        Q1,
        Q2,
        VA1,
        VA2,
        U1,
        U2,
        Q1D,
        Q2D,
        XD,
        YD,
        DQ1_EST,
        DQ2_EST,
        V,
        W,
        CIRCLE_R,
        CIRCLE_F,
        Q1_FIRST,
        Q2_FIRST,
        Q1_SECOND,
        Q2_SECOND,
        SWITCH_TIME,
        LINE_X0,
        LINE_Y0,
        LINE_X1,
        LINE_Y1,
        LINE_SPEED,
        SQ_X1,
        SQ_Y1,
        SQ_X2,
        SQ_Y2,
        SQ_X3,
        SQ_Y3,
        SQ_X4,
        SQ_Y4,
        SQUARE_SPEED,
        TS,
        TAU,
        COUNTS_PER_REV,
        G,
        KT,
        KE,
        R,
        VMAX,
        BL_PLUS1,
        BL_PLUS2,
        BL_MINUS1,
        BL_MINUS2,
        BL_THRESHOLD,
        A1,
        A2,
        A3,
        A4,
        BASE_C,
        SINGULARITY_THRESHOLD,
        THETA_LYAP, /* 10 */
    );
    /// First value reference after the fixed block (THETA_LYAP..THETA_LYAP+10).
    pub const DYN: u32 = THETA_LYAP + 10;
    pub const TASK: u32 = 0;
    pub const BACKLASH_COMPENSATION: u32 = 0;
}

/// Where the law-dependent vectors sit (value references), from [`Layout::of`].
#[derive(Clone, Copy, Debug)]
struct Layout {
    theta_hat: Option<u32>,
    c: Option<u32>,
    kp: Option<u32>,
    gamma: Option<u32>,
    gamma_pd: Option<u32>,
    theta0: Option<u32>,
    theta_nominal: Option<u32>,
}

impl Layout {
    fn of(kind: LawKind) -> Self {
        let mut next = vr::DYN;
        let mut take = |yes: bool, n: u32| {
            if yes {
                let s = next;
                next += n;
                Some(s)
            } else {
                None
            }
        };
        let adaptive = kind.is_adaptive();
        let bs = kind.is_backstepping();
        Layout {
            theta_hat: take(adaptive, 10),
            c: take(bs, 4),
            kp: take(!bs, 4),
            gamma: take(adaptive, 10),
            gamma_pd: take(kind == LawKind::AdaptivePd, 10),
            theta0: take(adaptive, 10),
            theta_nominal: take(!adaptive, 10),
        }
    }
}

fn table(kind: LawKind, id: &'static str, description: &str) -> ModelInfo {
    use vr::*;
    let d = ControllerConfig { law: kind, ..Default::default() };
    let lay = Layout::of(kind);
    let r = |name: &str, vr: u32, desc: &str| Variable::real(name, vr, desc);
    let p = |name: &str, vr: u32, desc: &str, x: f64, unit: &'static str| {
        r(name, vr, desc).parameter(Start::Real(x)).unit(unit)
    };
    let fb: &[&str] = &["q1", "q2"];
    let mut v = vec![
        r("q1", Q1, "Measured angle of link 1 (the plant's q1)")
            .input(Start::Real(d.set_point_second[0]))
            .unit("rad")
            .min(-1e3)
            .max(1e3),
        r("q2", Q2, "Measured angle of link 2 (the plant's q2)")
            .input(Start::Real(d.set_point_second[1]))
            .unit("rad")
            .min(-1e3)
            .max(1e3),
        r("Va1", VA1, "Armature voltage of motor 1: inverse of (5.2), backlash compensation, +-Vmax")
            .output()
            .unit("V")
            .depends_on(fb),
        r("Va2", VA2, "Armature voltage of motor 2: inverse of (5.2), backlash compensation, +-Vmax")
            .output()
            .unit("V")
            .depends_on(fb),
        r("u1", U1, "Joint torque 1 asked by the control law").output().unit("N.m").depends_on(fb),
        r("u2", U2, "Joint torque 2 asked by the control law").output().unit("N.m").depends_on(fb),
        r("q1d", Q1D, "Reference angle of link 1 (inverse kinematics (2.19)-(2.31) of the task)")
            .output()
            .unit("rad")
            .depends_on(&[]),
        r("q2d", Q2D, "Reference angle of link 2").output().unit("rad").depends_on(&[]),
        r("xd", XD, "Desired end-effector x").output().unit("m").depends_on(&[]),
        r("yd", YD, "Desired end-effector y").output().unit("m").depends_on(&[]),
        r("dq1_est", DQ1_EST, "Velocity estimate of link 1 by the digital filter (5.1)")
            .output()
            .unit("rad/s")
            .depends_on(fb),
        r("dq2_est", DQ2_EST, "Velocity estimate of link 2 by the digital filter (5.1)")
            .output()
            .unit("rad/s")
            .depends_on(fb),
        r("V", V, "Lyapunov function value of the law (with theta_lyapunov as the true Theta)").output().depends_on(fb),
        r("W", W, "Dissipation W = -dV/dt predicted by the law at this sample"),
        p("circle_r", CIRCLE_R, "Task 2: circle radius (centre (0, 0.85 - r), section 4.2.1)", d.circle_r, "m")
            .min(0.0)
            .max(10.0),
        p("circle_f", CIRCLE_F, "Task 2: tracking frequency", d.circle_f, "Hz").min(0.0).max(100.0),
        p(
            "q1_first",
            Q1_FIRST,
            "Task 1: first set point of q1, held until switch_time (Configuration 2)",
            d.set_point_first[0],
            "rad",
        )
        .min(-1e3)
        .max(1e3),
        p("q2_first", Q2_FIRST, "Task 1: first set point of q2 (Configuration 2)", d.set_point_first[1], "rad")
            .min(-1e3)
            .max(1e3),
        p("q1_second", Q1_SECOND, "Task 1: second set point of q1 (Configuration 1)", d.set_point_second[0], "rad")
            .min(-1e3)
            .max(1e3),
        p("q2_second", Q2_SECOND, "Task 1: second set point of q2 (Configuration 1)", d.set_point_second[1], "rad")
            .min(-1e3)
            .max(1e3),
        p(
            "switch_time",
            SWITCH_TIME,
            "Task 1: time of the switch from the first to the second set point",
            d.switch_time,
            "s",
        )
        .min(0.0)
        .max(1e6),
        p("line_x0", LINE_X0, "Task 3: start point x", d.line_from[0], "m").min(-10.0).max(10.0),
        p("line_y0", LINE_Y0, "Task 3: start point y", d.line_from[1], "m").min(-10.0).max(10.0),
        p("line_x1", LINE_X1, "Task 3: end point x", d.line_to[0], "m").min(-10.0).max(10.0),
        p("line_y1", LINE_Y1, "Task 3: end point y", d.line_to[1], "m").min(-10.0).max(10.0),
        p("line_speed", LINE_SPEED, "Task 3: speed along the line", d.line_speed, "m/s").min(0.0).max(100.0),
    ];
    for i in 0..4u32 {
        let a = d.square_apexes[i as usize];
        v.push(
            p(&format!("square_x{}", i + 1), SQ_X1 + 2 * i, &format!("Task 4: apex {} x", i + 1), a[0], "m")
                .min(-10.0)
                .max(10.0),
        );
        v.push(
            p(&format!("square_y{}", i + 1), SQ_Y1 + 2 * i, &format!("Task 4: apex {} y", i + 1), a[1], "m")
                .min(-10.0)
                .max(10.0),
        );
    }
    let k = d.motor;
    v.extend([
        p("square_speed", SQUARE_SPEED, "Task 4: speed along the square", d.square_speed, "m/s").min(0.0).max(100.0),
        p("Ts", TS, "Sampling period (section 5.1: 0.8 ms)", d.ts, "s").min(0.0).max(1.0),
        p("tau", TAU, "Time constant of the velocity filter (5.1) (section 5.1: 0.1)", d.tau, "s").min(0.0).max(100.0),
        p(
            "counts_per_rev",
            COUNTS_PER_REV,
            "Encoder counts per link revolution (0 = no quantization)",
            d.counts_per_rev,
            "1",
        )
        .min(0.0)
        .max(1e9),
        p("G", G, "Gear ratio used by the torque-to-voltage conversion (5.2)", k.g, "1").min(0.0).max(1e4),
        p("Kt", KT, "Torque constant (5.2)", k.kt, "N.m/A").min(0.0).max(10.0),
        p("Ke", KE, "Back-EMF constant (5.2)", k.ke, "V/(rad/s)").min(0.0).max(10.0),
        p("R", R, "Armature resistance (5.2)", k.r, "Ohm").min(0.0).max(1e3),
        p("Vmax", VMAX, "Voltage limit of the driver (15 V)", k.vmax, "V").min(0.0).max(1e9),
        p(
            "backlash_plus_1",
            BL_PLUS1,
            "Backlash compensation added to Va1 above the threshold (section 5.1)",
            d.backlash_plus[0],
            "V",
        )
        .min(-100.0)
        .max(100.0),
        p(
            "backlash_plus_2",
            BL_PLUS2,
            "Backlash compensation added to Va2 above the threshold",
            d.backlash_plus[1],
            "V",
        )
        .min(-100.0)
        .max(100.0),
        p(
            "backlash_minus_1",
            BL_MINUS1,
            "Backlash compensation added to Va1 below -threshold",
            d.backlash_minus[0],
            "V",
        )
        .min(-100.0)
        .max(100.0),
        p(
            "backlash_minus_2",
            BL_MINUS2,
            "Backlash compensation added to Va2 below -threshold",
            d.backlash_minus[1],
            "V",
        )
        .min(-100.0)
        .max(100.0),
        p(
            "backlash_threshold",
            BL_THRESHOLD,
            "Voltage threshold of the compensation (0.01 V)",
            d.backlash_threshold,
            "V",
        )
        .min(0.0)
        .max(100.0),
        p("a1", A1, "Link length a1 used by the controller's kinematics", d.a[0], "m").min(0.0).max(10.0),
        p("a2", A2, "Link length a2", d.a[1], "m").min(0.0).max(10.0),
        p("a3", A3, "Link length a3", d.a[2], "m").min(0.0).max(10.0),
        p("a4", A4, "Link length a4", d.a[3], "m").min(0.0).max(10.0),
        p("base_c", BASE_C, "Distance between the motor shafts used by the controller's kinematics", d.base_c, "m")
            .min(0.0)
            .max(10.0),
        p(
            "singularity_threshold",
            SINGULARITY_THRESHOLD,
            "Trajectories coming closer than this to a singular set are refused at initialization",
            d.singularity_threshold,
            "1",
        )
        .min(0.0)
        .max(1.0),
    ]);
    for i in 0..10u32 {
        v.push(
            p(
                &format!("theta_lyapunov_{}", i + 1),
                THETA_LYAP + i,
                &format!(
                    "theta{} used in the reported Lyapunov value V (default: the plant's Theta, section 2.1)",
                    i + 1
                ),
                d.theta_lyapunov[i as usize],
                "1",
            )
            .min(-THETA_BOUND)
            .max(THETA_BOUND),
        );
    }
    if let Some(b) = lay.theta_hat {
        for i in 0..10u32 {
            v.push(
                r(
                    &format!("theta_hat_{}", i + 1),
                    b + i,
                    &format!("Estimate of theta{} used at the current sample", i + 1),
                )
                .output()
                .depends_on(&[]),
            );
        }
    }
    if let Some(b) = lay.c {
        for i in 0..4u32 {
            v.push(
                p(
                    &format!("c{}", i + 1),
                    b + i,
                    &format!("Backstepping gain c{} (section 5.3: 20, 20, 80, 80)", i + 1),
                    d.c[i as usize],
                    "1",
                )
                .min(0.0)
                .max(GAIN_BOUND),
            );
        }
    }
    if let Some(b) = lay.kp {
        v.push(p("kp1", b, "Proportional gain kp1 (section 5.3: 1600)", d.kp[0], "1").min(0.0).max(GAIN_BOUND));
        v.push(p("kp2", b + 1, "Proportional gain kp2 (section 5.3: 1600)", d.kp[1], "1").min(0.0).max(GAIN_BOUND));
        v.push(p("kv1", b + 2, "Derivative gain kv1 (section 5.3: 80)", d.kv[0], "1").min(0.0).max(GAIN_BOUND));
        v.push(p("kv2", b + 3, "Derivative gain kv2 (section 5.3: 80)", d.kv[1], "1").min(0.0).max(GAIN_BOUND));
    }
    if let Some(b) = lay.gamma {
        for i in 0..10u32 {
            v.push(
                p(
                    &format!("gamma_{}", i + 1),
                    b + i,
                    &format!("Adaptation gain gamma{} (section 5.3)", i + 1),
                    d.gamma[i as usize],
                    "1",
                )
                .min(0.0)
                .max(GAIN_BOUND),
            );
        }
    }
    if let Some(b) = lay.gamma_pd {
        for i in 0..10u32 {
            v.push(
                p(
                    &format!("gamma_pd_{}", i + 1),
                    b + i,
                    &format!("Adaptation gain gamma_pd{} of the set-point APD (3.1.2; slots 3..10 used)", i + 1),
                    d.gamma_pd[i as usize],
                    "1",
                )
                .min(0.0)
                .max(GAIN_BOUND),
            );
        }
    }
    if let Some(b) = lay.theta0 {
        for i in 0..10u32 {
            v.push(
                p(
                    &format!("theta0_{}", i + 1),
                    b + i,
                    &format!("Initial estimate theta{}(0) (section 5.3)", i + 1),
                    d.theta0[i as usize],
                    "1",
                )
                .min(-THETA_BOUND)
                .max(THETA_BOUND),
            );
        }
    }
    if let Some(b) = lay.theta_nominal {
        for i in 0..10u32 {
            v.push(
                p(
                    &format!("theta_nominal_{}", i + 1),
                    b + i,
                    &format!("Nominal theta{} of the non-adaptive law (default: Table 2-1 without load)", i + 1),
                    d.theta_nominal[i as usize],
                    "1",
                )
                .min(-THETA_BOUND)
                .max(THETA_BOUND),
            );
        }
    }
    v.push(
        Variable::integer("task", vr::TASK, "1 = set point (Configuration 2 then 1), 2 = circle, 3 = line, 4 = square")
            .parameter(Start::Integer(d.task))
            .min(1.0)
            .max(4.0),
    );
    v.push(
        Variable::boolean(
            "backlash_compensation",
            vr::BACKLASH_COMPENSATION,
            "Voltage compensation of the gear backlash (section 5.1) on/off",
        )
        .parameter(Start::Boolean(d.backlash_compensation)),
    );
    ModelInfo {
        model_identifier: id,
        description: description.to_string(),
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("fivebar fmu-controller {}", env!("CARGO_PKG_VERSION")),
        variables: v,
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 5.0, tolerance: None, step_size: d.ts },
        cosim: CoSimFlags::default(),
        documentation_html: doc(kind),
    }
}

fn doc(kind: LawKind) -> String {
    let law = match kind {
        LawKind::AdaptiveBackstepping => "the adaptive backstepping laws of sections 3.1.1 (set point) and 4.1.1 (tracking), with the update law of Theta-hat",
        LawKind::Backstepping => "the backstepping laws of sections 3.1.1 and 4.1.1 with Theta fixed at its nominal value (the BS of chapter 5)",
        LawKind::AdaptivePd => "the adaptive PD laws of sections 3.1.2 (set point) and 4.1.2 (tracking), with the update law of Theta-hat",
        LawKind::Pd => "PD with gravity, Coriolis and centrifugal compensation from a nominal Theta (the PD of chapter 5)",
    };
    format!(
        "<h2>Equations and their sources in the thesis</h2>
<ul>
<li>Control law: {law}; reference trajectories of section 4.2 (circle centred at (0, 0.85 - r), line, square) through the inverse kinematics (2.19)-(2.31), or the set points of Fig. 3-1.</li>
<li>Sampling (section 5.1): period Ts = 0.8 ms, encoder quantization, velocity filter v(k+1) = (p(k+1) - p(k) + tau v(k)) / (tau + Ts) (5.1), tau = 0.1.</li>
<li>Torque to voltage by inverting (5.2): Va = R u / (G Kt) + Ke G w, then the backlash compensation of section 5.1 (+0.05 V / +0.35 V above 0.01 V, -0.65 V below -0.01 V) and the 15 V limit.</li>
<li>The update law of the adaptive laws is integrated by explicit Euler over each sample.</li>
<li>Defaults: section 5.3 (c = 20, 20, 80, 80; kp = 1600, kv = 80; gamma; Theta(0) = 0.08 0.08 0.02 0.02 0.03 0.03 1.8 1.8 0.6 0.6), task 2 circle r = 0.2 m, f = 0.2 Hz.</li>
</ul>
<h2>Sampling and communication steps</h2>
<p>Sample k is taken at t_k = t_start + k Ts. At a communication point with a sample due, the outputs are those of that sample computed from the inputs q1, q2 present there (direct feedthrough: set q1, q2, then read Va1, Va2). fmi2DoStep(t, h) commits every sample with t_k in [t, t + h) with the inputs held over the step; a sample at t + h waits for the next communication point. With h = Ts each step commits one sample; with other step sizes the inner samples see the held measurement and the outputs are held between samples. The trajectory time of sample k is k Ts.</p>"
    )
}

/// One controller FMU instance.
pub struct ControllerFmu<L: Law> {
    ctl: SampledController,
    t0: f64,
    _law: PhantomData<L>,
}

fn config_from(kind: LawKind, v: &Values) -> ControllerConfig {
    use vr::*;
    let lay = Layout::of(kind);
    let r = |k: u32| v.r[k as usize];
    let mut c = ControllerConfig { law: kind, ..Default::default() };
    c.task = v.i[TASK as usize];
    c.circle_r = r(CIRCLE_R);
    c.circle_f = r(CIRCLE_F);
    c.set_point_first = [r(Q1_FIRST), r(Q2_FIRST)];
    c.set_point_second = [r(Q1_SECOND), r(Q2_SECOND)];
    c.switch_time = r(SWITCH_TIME);
    c.line_from = [r(LINE_X0), r(LINE_Y0)];
    c.line_to = [r(LINE_X1), r(LINE_Y1)];
    c.line_speed = r(LINE_SPEED);
    for i in 0..4u32 {
        c.square_apexes[i as usize] = [r(SQ_X1 + 2 * i), r(SQ_Y1 + 2 * i)];
    }
    c.square_speed = r(SQUARE_SPEED);
    c.ts = r(TS);
    c.tau = r(TAU);
    c.counts_per_rev = r(COUNTS_PER_REV);
    c.motor.g = r(G);
    c.motor.kt = r(KT);
    c.motor.ke = r(KE);
    c.motor.r = r(R);
    c.motor.vmax = r(VMAX);
    c.backlash_compensation = v.b[BACKLASH_COMPENSATION as usize];
    c.backlash_plus = [r(BL_PLUS1), r(BL_PLUS2)];
    c.backlash_minus = [r(BL_MINUS1), r(BL_MINUS2)];
    c.backlash_threshold = r(BL_THRESHOLD);
    c.a = [r(A1), r(A2), r(A3), r(A4)];
    c.base_c = r(BASE_C);
    c.singularity_threshold = r(SINGULARITY_THRESHOLD);
    let vec10 = |b: u32| {
        let mut a = [0.0; 10];
        for (i, x) in a.iter_mut().enumerate() {
            *x = r(b + i as u32);
        }
        a
    };
    c.theta_lyapunov = vec10(THETA_LYAP);
    if let Some(b) = lay.c {
        c.c = [r(b), r(b + 1), r(b + 2), r(b + 3)];
    }
    if let Some(b) = lay.kp {
        c.kp = [r(b), r(b + 1)];
        c.kv = [r(b + 2), r(b + 3)];
    }
    if let Some(b) = lay.gamma {
        c.gamma = vec10(b);
    }
    if let Some(b) = lay.gamma_pd {
        c.gamma_pd = vec10(b);
    }
    if let Some(b) = lay.theta0 {
        c.theta0 = vec10(b);
    }
    if let Some(b) = lay.theta_nominal {
        c.theta_nominal = vec10(b);
    }
    c
}

impl<L: Law> ControllerFmu<L> {
    fn ts(&self) -> f64 {
        self.ctl.config.ts
    }
    fn t_k(&self, k: u64) -> f64 {
        self.t0 + k as f64 * self.ts()
    }
    fn tol(&self, t: f64) -> f64 {
        1e-6 * self.ts() + 16.0 * f64::EPSILON * t.abs()
    }
    fn q(v: &Values) -> Vec2 {
        Vec2::new(v.r[vr::Q1 as usize], v.r[vr::Q2 as usize])
    }
    fn write(v: &mut Values, o: &ControllerOutput) {
        use vr::*;
        let r = &mut v.r;
        r[VA1 as usize] = o.va[0];
        r[VA2 as usize] = o.va[1];
        r[U1 as usize] = o.u[0];
        r[U2 as usize] = o.u[1];
        r[Q1D as usize] = o.q_d[0];
        r[Q2D as usize] = o.q_d[1];
        r[XD as usize] = o.ee_d[0];
        r[YD as usize] = o.ee_d[1];
        r[DQ1_EST as usize] = o.qdot_est[0];
        r[DQ2_EST as usize] = o.qdot_est[1];
        r[V as usize] = o.v;
        r[W as usize] = o.w;
        if let Some(b) = Layout::of(L::KIND).theta_hat {
            for i in 0..10 {
                r[b as usize + i] = o.theta_hat[i];
            }
        }
    }
    /// If a sample is due at `t`, writes the outputs it would produce with the current inputs.
    fn preview(&self, v: &mut Values, t: f64) {
        if (self.t_k(self.ctl.k) - t).abs() <= self.tol(t) {
            let mut c = self.ctl.clone();
            let o = c.sample(Self::q(v));
            Self::write(v, &o);
        }
    }
}

impl<L: Law> Model for ControllerFmu<L> {
    type Snapshot = SampledController;

    fn spec() -> &'static ModelSpec {
        L::spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let cfg = config_from(L::KIND, values);
        let ctl = SampledController::new(cfg).map_err(|e| ModelError::error(format!("{}: {e}", L::IDENTIFIER)))?;
        let m = ControllerFmu::<L> { ctl, t0: exp.start_time, _law: PhantomData };
        m.preview(values, exp.start_time);
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        self.preview(values, t);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), ModelError> {
        let end = t + h;
        let tol = self.tol(end);
        let n = ((end - self.t_k(self.ctl.k)) / self.ts()).ceil();
        if n > MAX_SAMPLES_PER_STEP {
            return Err(ModelError::error(format!(
                "communicationStepSize = {h} s would take {n:e} samples of Ts = {} s (at most {MAX_SAMPLES_PER_STEP:e} per step)",
                self.ts()
            )));
        }
        let q = Self::q(values);
        while self.t_k(self.ctl.k) < end - tol {
            let o = self.ctl.sample(q);
            if !(o.va.iter().chain(o.u.iter()).all(|x| x.is_finite())) {
                return Err(ModelError::error(format!(
                    "the control law produced a non-finite output at t = {} s (q1 = {}, q2 = {} rad): check gains and Theta",
                    self.t_k(self.ctl.k - 1),
                    q[0],
                    q[1]
                )));
            }
            Self::write(values, &o);
        }
        self.preview(values, end);
        Ok(())
    }

    fn snapshot(&self) -> SampledController {
        self.ctl.clone()
    }

    fn restore(&mut self, s: &SampledController) -> Result<(), ModelError> {
        self.ctl = s.clone();
        Ok(())
    }

    /// The snapshot's configuration is the one the parameters give (so Vmax > 0, Ts > 0, the
    /// gains as set) and its last outputs are finite.
    fn validate(init: &Values, s: &SampledController) -> Result<(), ModelError> {
        let cfg = config_from(L::KIND, init);
        if s.config != cfg {
            return Err(ModelError::error(format!(
                "{}: the controller snapshot's configuration (Vmax = {} V, Ts = {} s, ...) differs from the parameters (Vmax = {} V, Ts = {} s, ...)",
                L::IDENTIFIER,
                s.config.motor.vmax,
                s.config.ts,
                cfg.motor.vmax,
                cfg.ts
            )));
        }
        let o = &s.last;
        let finite = o.va.iter().chain(&o.u).chain(&o.qdot_est).chain(&o.theta_hat).chain([&o.v, &o.w]);
        if !finite.into_iter().all(|x| x.is_finite()) {
            return Err(ModelError::error(format!(
                "{}: the controller snapshot's last outputs are not finite",
                L::IDENTIFIER
            )));
        }
        Ok(())
    }

    fn step_warning(&self, t: f64, h: f64) -> Option<String> {
        let n = ((t + h - self.t_k(self.ctl.k)) / self.ts()).ceil();
        (n > LONG_STEP_SAMPLES && n <= MAX_SAMPLES_PER_STEP).then(|| {
            format!(
                "communicationStepSize = {h} s spans {n:e} samples of Ts = {} s (more than {LONG_STEP_SAMPLES:e}): for a sampled controller this is most likely a unit mistake; the step is taken",
                self.ts()
            )
        })
    }
}

pub type AdaptiveBackstepping = ControllerFmu<Abs>;
pub type Backstepping = ControllerFmu<Bs>;
pub type AdaptivePD = ControllerFmu<Apd>;
pub type PD = ControllerFmu<Pd>;

fivebar_fmi2::export_fmi2!(AdaptiveBackstepping, Backstepping, AdaptivePD, PD);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_consistent_and_defaults_are_section_5_3() {
        let specs = [Abs::spec(), Bs::spec(), Apd::spec(), Pd::spec()];
        for s in specs {
            s.info.check().unwrap();
            s.info.to_xml().unwrap();
        }
        let mut guids: Vec<&str> = specs.iter().map(|s| s.guid.as_str()).collect();
        guids.sort();
        guids.dedup();
        assert_eq!(guids.len(), 4);
        // The configuration read back from the start values is ControllerConfig's default.
        for (kind, s) in [(LawKind::AdaptiveBackstepping, specs[0]), (LawKind::Pd, specs[3])] {
            let c = config_from(kind, &s.start_values());
            assert_eq!(c, ControllerConfig { law: kind, ..Default::default() });
        }
        assert!(Abs::spec().info.by_name("theta_hat_10").is_some());
        assert!(Pd::spec().info.by_name("theta_hat_1").is_none());
        assert!(Apd::spec().info.by_name("gamma_pd_3").is_some());
    }
}
