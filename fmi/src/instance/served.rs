//! What an instance serves ([`Served`]): the co-simulation model of a [`Model`] ([`Cs`]) or the
//! Model Exchange model of a [`MeModel`] ([`Me`]). The instance holds that model itself
//! ([`Served::Model`]), and what differs between the interfaces (the model's functions, the
//! column of the state table, the step, the Model Exchange functions) is fixed by the instance's
//! type: neither interface branches on the other at run time.

use std::marker::PhantomData;

use serde::{de::DeserializeOwned, Serialize};

use super::{Erased, ErasedMe, Instance};
use crate::model::{ContinuousModel, Experiment, MeModel, Model, ModelError, Values};
use crate::state_table::{Call, Interface};
use crate::types::Status;

/// One interface of a model, as the instance drives it: the model it holds, the model's
/// functions the instance calls, and the interface's own instance functions.
pub trait Served: Sized + Send + 'static {
    /// The model an instance of this interface holds.
    type Model: Send + 'static;
    /// The model's internal state in an FMU state.
    type Snapshot: Serialize + DeserializeOwned + Clone + Send + 'static;
    /// The interface (the column of the state table).
    const INTERFACE: Interface;

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self::Model, ModelError>;
    fn calculate(m: &mut Self::Model, values: &mut Values, t: f64) -> Result<(), ModelError>;
    fn snapshot(m: &Self::Model) -> Self::Snapshot;
    fn restore(m: &mut Self::Model, s: &Self::Snapshot) -> Result<(), ModelError>;
    /// Checks a snapshot before it is restored into an instance of this interface.
    fn validate(init: &Values, s: &Self::Snapshot) -> Result<(), ModelError>;
    fn init_warning(m: &Self::Model) -> Option<String>;
    fn init_info(m: &Self::Model) -> Option<String>;
    /// The continuous states x of the model; `None` for an interface without them.
    fn states(m: &mut Self::Model) -> Option<&mut [f64]>;
    /// fmi2DoStep / fmi3DoStep on an instance of this interface (the state table has allowed it).
    fn do_step(inst: &mut Instance<Self>, t: f64, h: f64) -> Status;
    /// The Model Exchange functions of an instance of this interface; `None` for co-simulation.
    fn model_exchange(inst: &mut Instance<Self>) -> Option<&mut dyn ErasedMe>;
}

/// The co-simulation interface of the model `M`.
pub struct Cs<M>(PhantomData<fn() -> M>);

/// The Model Exchange interface of the model `E`.
pub struct Me<E>(PhantomData<fn() -> E>);

impl<M: Model> Served for Cs<M> {
    type Model = M;
    type Snapshot = M::Snapshot;
    const INTERFACE: Interface = Interface::CoSimulation;

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<M, ModelError> {
        M::initialize(values, exp)
    }
    fn calculate(m: &mut M, values: &mut Values, t: f64) -> Result<(), ModelError> {
        m.calculate(values, t)
    }
    fn snapshot(m: &M) -> M::Snapshot {
        m.snapshot()
    }
    fn restore(m: &mut M, s: &M::Snapshot) -> Result<(), ModelError> {
        m.restore(s)
    }
    fn validate(init: &Values, s: &M::Snapshot) -> Result<(), ModelError> {
        M::validate(init, s)
    }
    fn init_warning(m: &M) -> Option<String> {
        m.init_warning()
    }
    fn init_info(m: &M) -> Option<String> {
        m.init_info()
    }
    fn states(_m: &mut M) -> Option<&mut [f64]> {
        None
    }
    #[inline]
    fn do_step(inst: &mut Instance<Self>, t: f64, h: f64) -> Status {
        inst.step(t, h)
    }
    fn model_exchange(_inst: &mut Instance<Self>) -> Option<&mut dyn ErasedMe> {
        None
    }
}

impl<E: MeModel> Served for Me<E> {
    type Model = E;
    type Snapshot = <E::Cs as Model>::Snapshot;
    const INTERFACE: Interface = Interface::ModelExchange;

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<E, ModelError> {
        E::initialize(values, exp)
    }
    fn calculate(m: &mut E, values: &mut Values, t: f64) -> Result<(), ModelError> {
        m.calculate(values, t)
    }
    fn snapshot(m: &E) -> Self::Snapshot {
        m.snapshot()
    }
    fn restore(m: &mut E, s: &Self::Snapshot) -> Result<(), ModelError> {
        m.restore(s)
    }
    fn validate(init: &Values, s: &Self::Snapshot) -> Result<(), ModelError> {
        <E as MeModel>::validate(init, s)
    }
    fn init_warning(_m: &E) -> Option<String> {
        None
    }
    fn init_info(m: &E) -> Option<String> {
        m.init_info()
    }
    fn states(m: &mut E) -> Option<&mut [f64]> {
        Some(ContinuousModel::states(m))
    }
    /// The state table allows fmi2DoStep / fmi3DoStep in no Model Exchange state, so the C
    /// functions refuse the call before it gets here; refused with the table's reason all the
    /// same.
    fn do_step(inst: &mut Instance<Self>, _t: f64, _h: f64) -> Status {
        let api = inst.api();
        inst.log.log(Status::Error, &Call::DoStep.refusal_for(api, Interface::ModelExchange, inst.run.state));
        Status::Error
    }
    fn model_exchange(inst: &mut Instance<Self>) -> Option<&mut dyn ErasedMe> {
        Some(inst)
    }
}
