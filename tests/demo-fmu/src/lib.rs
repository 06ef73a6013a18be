//! `Demo`, a test-only FMU: y = gain u + offset, held over each step. It exists to show that a
//! variable is declared in one place: with the feature `extra` its declaration has one more line,
//! the parameter `gain` (without it, `gain` keeps its default 1 and is not an FMU variable).
//! python/tests/test_one_declaration.py builds both and follows that line into
//! modelDescription.xml, the setter, the Python options and the SSP parameter set.

use std::sync::OnceLock;

use fivebar_fmi::declare::Declaration;
use fivebar_fmi::{Experiment, Model, ModelError, ModelSpec, Values};

/// The typed configuration.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    pub gain: f64,
    pub offset: f64,
}

#[derive(Clone, Debug, Default)]
pub struct DemoInput {
    pub u: f64,
}

pub struct DemoOutput {
    pub y: f64,
}

type Decl = Declaration<DemoConfig, DemoInput, DemoOutput>;

#[rustfmt::skip]
fn declare() -> Decl {
    let mut d: Decl = Declaration::new(DemoConfig { gain: 1.0, offset: 0.5 }, DemoInput::default());
    d.input("u", 1, "Input", |u, _| &mut u.u).unit("1").range(-1e6, 1e6);
    d.output("y", 1, "gain u + offset", |y, _| y.y).unit("1").depends_on(&["u"]);
    d.param("offset", 1, "Offset added to the output", |c, _| &mut c.offset).unit("1").range(-10.0, 10.0);
    #[cfg(feature = "extra")]
    d.param("gain", 1, "Gain of the input", |c, _| &mut c.gain).unit("1").range(0.0, 100.0);
    d
}

fn declared() -> &'static (Decl, ModelSpec) {
    static D: OnceLock<(Decl, ModelSpec)> = OnceLock::new();
    D.get_or_init(|| {
        declare().finish(fivebar_fmi::header!("Demo", "y = gain u + offset (test-only)", "", 10.0, 0.8e-3))
    })
}

pub struct Demo {
    cfg: DemoConfig,
}

impl Demo {
    fn write(&self, v: &mut Values) {
        let d = &declared().0;
        d.write(&DemoOutput { y: self.cfg.gain * d.inputs(v).u + self.cfg.offset }, v);
    }
}

impl Model for Demo {
    type Snapshot = ();

    fn spec() -> &'static ModelSpec {
        &declared().1
    }

    fn initialize(values: &mut Values, _exp: &Experiment) -> Result<Self, ModelError> {
        let m = Demo { cfg: declared().0.config(values)? };
        m.write(values);
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        self.write(values);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, _h: f64) -> Result<(), ModelError> {
        self.write(values);
        Ok(())
    }

    fn snapshot(&self) {}

    fn restore(&mut self, _s: &()) -> Result<(), ModelError> {
        Ok(())
    }
}

fivebar_fmi::export!(fmi2: Demo);
