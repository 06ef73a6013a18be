//! The small table the unit tests of the crate check the checks and writers with.

use crate::{CoSimFlags, DefaultExperiment, ModelInfo, Start, Variable};

/// Five Reals (an input, an exact output, its derivative, a calculated output, a parameter) and
/// an Integer parameter, co-simulation only.
pub(crate) fn info() -> ModelInfo {
    ModelInfo {
        model_identifier: "Demo",
        description: "demo".into(),
        version: "1.2.3",
        generation_tool: "test".into(),
        variables: vec![
            Variable::real("u", 0, "input").input(Start::Real(0.0)).unit("N.m"),
            Variable::real("x", 1, "state").output().exact(Start::Real(1.0)).unit("rad").depends_on(&[]),
            Variable::real("der(x)", 2, "rate").unit("rad/s").derivative_of("x"),
            Variable::real("y", 3, "output").output().unit("rad").depends_on(&["u"]).initial_depends_on(&["u", "k"]),
            Variable::real("k", 4, "gain").parameter(Start::Real(2.0)).min(0.0),
            Variable::integer("mode", 0, "mode").parameter(Start::Integer(1)).min(1.0).max(3.0),
        ],
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, tolerance: None, step_size: 1e-3 },
        cosim: CoSimFlags::default(),
        model_exchange: None,
        documentation_html: String::new(),
    }
}
