//! The four controller FMUs, one per control law, in one shared library (fmi2Instantiate picks
//! the law by GUID; the packaging copies the library under each modelIdentifier):
//! `AdaptiveBackstepping`, `Backstepping`, `AdaptivePD`, `PD`. Each is
//! `fivebar_core::control::sampled::SampledController`, the chapter-5 controller with its sampling
//! schedule under communication steps, behind the variables of [`variables`].

use std::marker::PhantomData;
use std::sync::OnceLock;

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_fmi::{Experiment, Model, ModelError, ModelSpec, Values};

pub mod variables;
pub use variables::{Decl, Measured, GAIN_BOUND, THETA_BOUND};

/// A control law as a type (one FMU each).
pub trait Law: Send + 'static {
    const KIND: LawKind;
    fn declared() -> &'static (Decl, ModelSpec);
    fn spec() -> &'static ModelSpec {
        &Self::declared().1
    }
}

/// One line per law: `type: LawKind, modelIdentifier, description, the law in the documentation`.
macro_rules! laws {
    ($($t:ident: $kind:ident, $id:literal, $description:literal, $law:literal;)*) => {$(
        pub struct $t;
        impl Law for $t {
            const KIND: LawKind = LawKind::$kind;
            fn declared() -> &'static (Decl, ModelSpec) {
                static D: OnceLock<(Decl, ModelSpec)> = OnceLock::new();
                D.get_or_init(|| finish(Self::KIND, $id, $description, $law))
            }
        }
    )*};
}

laws! {
    Abs: AdaptiveBackstepping, "AdaptiveBackstepping", "Adaptive backstepping (ABS) controller of the five-bar robot: set point (3.1.1) and tracking (4.1.1) laws, sampled as in chapter 5", "the adaptive backstepping laws of sections 3.1.1 (set point) and 4.1.1 (tracking), with the update law of Theta-hat";
    Bs: Backstepping, "Backstepping", "Backstepping (BS) controller with a nominal Theta (the non-adaptive law of chapter 5), sampled as in chapter 5", "the backstepping laws of sections 3.1.1 and 4.1.1 with Theta fixed at its nominal value (the BS of chapter 5)";
    Apd: AdaptivePd, "AdaptivePD", "Adaptive PD (APD) controller with compensation terms: set point (3.1.2) and tracking (4.1.2) laws, sampled as in chapter 5", "the adaptive PD laws of sections 3.1.2 (set point) and 4.1.2 (tracking), with the update law of Theta-hat";
    Pd: Pd, "PD", "PD controller with gravity, Coriolis and centrifugal compensation from a nominal Theta (chapter 5), sampled as in chapter 5", "PD with gravity, Coriolis and centrifugal compensation from a nominal Theta (the PD of chapter 5)";
}

fn finish(kind: LawKind, id: &'static str, description: &str, law: &str) -> (Decl, ModelSpec) {
    let step_size = ControllerConfig::default().ts;
    let doc = include_str!("doc.html").trim_end().replace("{LAW}", law);
    variables::declare(kind).finish(fivebar_fmi::header!(id, description, doc, 5.0, step_size))
}

/// One controller FMU instance.
pub struct ControllerFmu<L: Law> {
    ctl: SampledController,
    _law: PhantomData<L>,
}

impl<L: Law> ControllerFmu<L> {
    fn decl() -> &'static Decl {
        &L::declared().0
    }
    fn fail(e: impl std::fmt::Display) -> ModelError {
        ModelError::error(format!("{}: {e}", L::spec().info.model_identifier))
    }
    /// If a sample is due at `t`, writes the outputs it would produce with the current inputs.
    fn preview(&self, v: &mut Values, t: f64) {
        if let Some(o) = self.ctl.preview(t, Self::decl().inputs(v).q) {
            Self::decl().write(&o, v);
        }
    }
}

impl<L: Law> Model for ControllerFmu<L> {
    type Snapshot = SampledController;

    fn spec() -> &'static ModelSpec {
        L::spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let mut ctl = SampledController::new(Self::decl().config(values)?).map_err(Self::fail)?;
        ctl.set_start_time(exp.start_time);
        let m = ControllerFmu::<L> { ctl, _law: PhantomData };
        m.preview(values, exp.start_time);
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        self.preview(values, t);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), ModelError> {
        let q = Self::decl().inputs(values).q;
        self.ctl.advance(t, h, q, |o| Self::decl().write(o, values)).map_err(|e| ModelError::error(e.to_string()))?;
        self.preview(values, t + h);
        Ok(())
    }

    fn snapshot(&self) -> SampledController {
        self.ctl.clone()
    }

    fn restore(&mut self, s: &SampledController) -> Result<(), ModelError> {
        self.ctl = s.clone();
        Ok(())
    }

    fn validate(init: &Values, s: &SampledController) -> Result<(), ModelError> {
        s.check_saved(&Self::decl().config(init)?).map_err(Self::fail)
    }

    fn init_warning(&self) -> Option<String> {
        (self.ctl.config.computation_delay == 0).then(|| {
            format!("{}: {}", L::spec().info.model_identifier, include_str!("direct_feedthrough.txt").trim_end())
        })
    }

    fn step_warning(&self, t: f64, h: f64) -> Option<String> {
        self.ctl.step_warning(t, h)
    }
}

pub type AdaptiveBackstepping = ControllerFmu<Abs>;
pub type Backstepping = ControllerFmu<Bs>;
pub type AdaptivePD = ControllerFmu<Apd>;
pub type PD = ControllerFmu<Pd>;

fivebar_fmi::export!(fmi2, fmi3: AdaptiveBackstepping, Backstepping, AdaptivePD, PD);
