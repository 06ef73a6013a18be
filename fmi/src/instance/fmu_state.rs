//! FMU states: what one holds (`Saved`: the run and the model's snapshot), the in-memory
//! handle with its header (`StateBox`), the serialized layout with its checksum, and the
//! validation of every state before it is used.

use std::ffi::c_void;

use model_description::{Initial, VarType};
use serde::{Deserialize, Serialize};

use super::checks::{check_values, importer_set, same_shape};
use super::{Erased, FmuStates, Instance, Run, Served};
use crate::state_table::{reachable, Api, Call, FmuState};
use crate::types::Status;

const STATE_MAGIC: u64 = 0x4642_5354_4154_4532; // "FBSTATE2"
const SER_MAGIC: &[u8; 8] = b"FIVEBAR2";
/// Version 2: the body carries its length and an FNV-1a 64 checksum. Version 3: the run carries
/// the time bounds of Model Exchange ([`Run::event_time`], [`Run::completed`]).
const SER_VERSION: u32 = 3;
/// Longest GUID accepted in a serialized state header (ours are 35 characters).
const MAX_GUID_LEN: usize = 256;

/// What an FMU state holds: the run and the model's snapshot.
#[derive(Clone, Serialize, Deserialize)]
pub(crate) struct Saved<S> {
    run: Run,
    model: Option<S>,
}

/// An fmi2FMUstate: a header checked before the cast, then the saved state.
#[repr(C)]
pub(crate) struct StateBox<S> {
    magic: u64,
    guid_hash: u64,
    saved: Saved<S>,
}

/// FNV-1a 64-bit hash (GUID tag of in-memory states, checksum of serialized ones): the
/// description's hash with its standard offset basis.
fn fnv1a(bytes: &[u8]) -> u64 {
    model_description::fnv1a64(bytes, model_description::FNV1A64_OFFSET_BASIS)
}

impl<S: Served> Instance<S> {
    pub(super) fn to_box(&self) -> Box<StateBox<S::Snapshot>> {
        Box::new(StateBox {
            magic: STATE_MAGIC,
            guid_hash: fnv1a(self.spec.guid.as_bytes()),
            saved: Saved { run: self.run.clone(), model: self.model.as_ref().map(S::snapshot) },
        })
    }

    /// Checks that `p` is a live FMU state of this instance.
    pub(super) fn check_state_ptr(&self, function: &str, p: *mut c_void) -> Result<*mut StateBox<S::Snapshot>, Status> {
        if p.is_null() {
            return Err(self.fail(Status::Error, function, "the FMU state pointer is NULL"));
        }
        let sp = p as *mut StateBox<S::Snapshot>;
        if !self.live_states.contains(&sp) {
            return Err(self.fail(
                Status::Error,
                function,
                &format!(
                    "the FMU state was not created by {}/{} of this instance, or was already freed",
                    self.name(Call::GetFmuState),
                    self.name(Call::DeSerializeFmuState)
                ),
            ));
        }
        let b = unsafe { &*sp };
        if b.magic != STATE_MAGIC || b.guid_hash != fnv1a(self.spec.guid.as_bytes()) {
            return Err(self.fail(Status::Error, function, "the FMU state is corrupt"));
        }
        Ok(sp)
    }

    /// Everything a saved state must satisfy before it is used: shapes of the value vectors,
    /// finite values, parameters and inputs within their ranges, a phase consistent with the
    /// presence of a model, a finite time bookkeeping, and the model's own checks.
    pub(super) fn validate_saved(&self, s: &Saved<S::Snapshot>) -> Result<(), String> {
        let r = &s.run;
        let spec = self.spec;
        if !same_shape(spec, &r.values) || !r.init_values.as_ref().is_none_or(|v| same_shape(spec, v)) {
            return Err(format!(
                "the state's value vectors do not match the variable table of {} (Real {}, Integer {}, Boolean {}, String {})",
                spec.info.model_identifier,
                spec.count(VarType::Real),
                spec.count(VarType::Integer),
                spec.count(VarType::Boolean),
                spec.count(VarType::String)
            ));
        }
        if reachable(self.api(), self.iface()) & (1 << r.state as u8) == 0 {
            return Err(format!(
                "the state is in phase {}, which an FMI {} {} instance cannot be in; restore it into an instance of the interface (and, for the error and stepFailed phases, of the FMI version) it was saved from",
                r.state.name_in(self.api()),
                if self.api() == Api::Fmi2 { "2.0" } else { "3.0" },
                self.iface().name()
            ));
        }
        // FMI 3.0 also terminates an instance without a model (an error before initialization).
        let with_model = match r.state {
            FmuState::StepComplete | FmuState::StepFailed | FmuState::EventMode | FmuState::ContinuousTimeMode => true,
            FmuState::Terminated => self.api() == Api::Fmi2,
            _ => false,
        };
        if with_model && s.model.is_none() {
            return Err(format!("the state is in phase {} but holds no model", r.state.name_in(self.api())));
        }
        if s.model.is_some() && (r.init_values.is_none() || r.state == FmuState::Instantiated) {
            return Err(format!(
                "the state holds a model but {}",
                if r.state == FmuState::Instantiated {
                    "is in phase instantiated".to_string()
                } else {
                    "not the values it was initialised from".to_string()
                }
            ));
        }
        let times = [("time", r.time), ("startTime", r.start_time), ("last step size", r.last_h)];
        let more = [("last successful time", r.last_successful_time), ("event time", r.event_time)];
        let completed = r.completed.iter().flatten().map(|&t| ("time of a completed integrator step", t));
        for (name, x) in times.into_iter().chain(more).chain(completed) {
            if !x.is_finite() {
                return Err(format!("the state's {name} = {x} is not finite"));
            }
        }
        if r.last_h < 0.0 || r.stop_time.is_some_and(|t| !(t.is_finite() && t >= r.start_time)) {
            return Err(format!("the state's step size {} or stopTime {:?} is invalid", r.last_h, r.stop_time));
        }
        if r.tolerance.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            return Err(format!("the state's tolerance {:?} is invalid", r.tolerance));
        }
        // Every Real must be finite (outputs included: a restored state is read under fmi2OK).
        if let Some(k) = r.values.r.iter().position(|x| !x.is_finite()) {
            let name = spec.variable(VarType::Real, k as u32).map_or("?", |v| v.name.as_str());
            return Err(format!("{name} = {} in the state is not finite", r.values.r[k]));
        }
        check_values(self.api(), spec, &r.values, importer_set)?;
        if let Some(init) = &r.init_values {
            // Parameters, inputs and the exact start values the model was built from.
            check_values(self.api(), spec, init, |v| importer_set(v) || v.initial == Some(Initial::Exact))?;
        }
        if let (Some(snap), Some(init)) = (&s.model, &r.init_values) {
            S::validate(init, snap).map_err(|e| e.message)?;
        }
        Ok(())
    }

    /// Restores `s`; a state that fails validation, or whose model cannot be rebuilt or restored,
    /// is refused with the instance left exactly as it was.
    pub(super) fn apply_saved(&mut self, s: &Saved<S::Snapshot>) -> Status {
        let f = self.name(Call::SetFmuState);
        if let Err(e) = self.validate_saved(s) {
            return self.fail(Status::Error, f, &format!("the FMU state is refused: {e}"));
        }
        // Rebuild the model unless the current one was initialised from the same values.
        let model = match (&s.model, &s.run.init_values) {
            (Some(snap), Some(init)) => {
                let same = self.model.is_some() && self.run.init_values.as_ref() == Some(init);
                let mut fresh = None;
                if !same {
                    let mut vals = init.clone();
                    match S::initialize(&mut vals, &s.run.experiment()) {
                        Ok(m) => fresh = Some(m),
                        Err(e) => {
                            return self.fail(
                                Status::Error,
                                f,
                                &format!("cannot rebuild the model of the saved state: {}", e.message),
                            )
                        }
                    }
                }
                let target = match fresh.as_mut() {
                    Some(m) => m,
                    None => self.model.as_mut().expect("same initial values imply a model"),
                };
                let backup = S::snapshot(target);
                if let Err(e) = S::restore(target, snap) {
                    // Restores validate before they change anything; put back the old snapshot
                    // anyway so a refused state leaves the instance as it was.
                    let _ = S::restore(target, &backup);
                    return self.fail(Status::Error, f, &format!("cannot restore the saved state: {}", e.message));
                }
                fresh.or_else(|| self.model.take())
            }
            _ => None,
        };
        self.model = model;
        self.run = s.run.clone();
        self.log.debug(
            "logEvents",
            &format!("{f}: restored state {} at t = {}", self.run.state.name_in(self.api()), self.run.time),
        );
        Status::Ok
    }

    pub(super) fn decode(&self, b: &[u8]) -> Result<Saved<S::Snapshot>, String> {
        decode(&self.spec.guid, self.spec.info.model_identifier, b)
    }
}

impl<S: Served> FmuStates for Instance<S> {
    fn get_fmu_state(&mut self, state: &mut *mut c_void) -> Status {
        let f = self.name(Call::GetFmuState);
        if !state.is_null() {
            // Overwrite an existing state of this instance in place (FMI 2.0 allows reuse).
            let sp = match self.check_state_ptr(f, *state) {
                Ok(p) => p,
                Err(s) => return s,
            };
            let b = self.to_box();
            unsafe { (*sp).saved = b.saved };
            return Status::Ok;
        }
        let p = Box::into_raw(self.to_box());
        self.live_states.push(p);
        *state = p as *mut c_void;
        self.log.debug(
            "logEvents",
            &format!("{f}: saved state {} at t = {}", self.run.state.name_in(self.api()), self.run.time),
        );
        Status::Ok
    }

    fn set_fmu_state(&mut self, state: *mut c_void) -> Status {
        let sp = match self.check_state_ptr(self.name(Call::SetFmuState), state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        let saved = unsafe { (*sp).saved.clone() };
        self.apply_saved(&saved)
    }

    fn free_fmu_state(&mut self, state: &mut *mut c_void) -> Status {
        if state.is_null() {
            return Status::Ok;
        }
        let sp = match self.check_state_ptr(self.name(Call::FreeFmuState), *state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        self.live_states.retain(|&p| p != sp);
        unsafe { drop(Box::from_raw(sp)) };
        *state = std::ptr::null_mut();
        Status::Ok
    }

    fn serialized_size(&mut self, state: *mut c_void) -> Result<usize, Status> {
        let f = self.name(Call::SerializedFmuStateSize);
        let sp = self.check_state_ptr(f, state)?;
        let bytes = encode(&self.spec.guid, unsafe { &(*sp).saved });
        match bytes {
            Ok(b) => Ok(b.len()),
            Err(e) => Err(self.fail(Status::Error, f, &e)),
        }
    }

    fn serialize(&mut self, state: *mut c_void, out: &mut [u8]) -> Status {
        let f = self.name(Call::SerializeFmuState);
        let sp = match self.check_state_ptr(f, state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        let bytes = match encode(&self.spec.guid, unsafe { &(*sp).saved }) {
            Ok(b) => b,
            Err(e) => return self.fail(Status::Error, f, &e),
        };
        if out.len() != bytes.len() {
            return self.fail(
                Status::Error,
                f,
                &format!(
                    "size = {} does not match {} = {}",
                    out.len(),
                    self.name(Call::SerializedFmuStateSize),
                    bytes.len()
                ),
            );
        }
        out.copy_from_slice(&bytes);
        Status::Ok
    }

    fn deserialize(&mut self, bytes: &[u8], state: &mut *mut c_void) -> Status {
        let f = self.name(Call::DeSerializeFmuState);
        let saved = match self.decode(bytes) {
            Ok(s) => s,
            Err(e) => return self.fail(Status::Error, f, &e),
        };
        if let Err(e) = self.validate_saved(&saved) {
            return self.fail(Status::Error, f, &format!("the serialized state is refused: {e}"));
        }
        if !state.is_null() {
            let sp = match self.check_state_ptr(f, *state) {
                Ok(p) => p,
                Err(s) => return s,
            };
            unsafe { (*sp).saved = saved };
            return Status::Ok;
        }
        let b = Box::new(StateBox { magic: STATE_MAGIC, guid_hash: fnv1a(self.spec.guid.as_bytes()), saved });
        let p = Box::into_raw(b);
        self.live_states.push(p);
        *state = p as *mut c_void;
        Status::Ok
    }
}

/// Serialized layout: magic `FIVEBAR2` | format version (u32 LE) | GUID length (u32 LE) | GUID |
/// body length (u64 LE) | FNV-1a 64 checksum of the body (u64 LE) | body (serde + postcard).
fn encode<S: Serialize>(guid: &str, s: &Saved<S>) -> Result<Vec<u8>, String> {
    let body = postcard::to_allocvec(s).map_err(|e| format!("serialisation failed: {e}"))?;
    let mut out = Vec::with_capacity(body.len() + 32 + guid.len());
    out.extend_from_slice(SER_MAGIC);
    out.extend_from_slice(&SER_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Checks header, version, GUID, length and checksum (every length before it is used to index),
/// then decodes the body, refusing bytes left over.
fn decode<S: for<'de> Deserialize<'de>>(guid: &str, model: &str, b: &[u8]) -> Result<Saved<S>, String> {
    if b.len() < 16 || &b[0..8] != SER_MAGIC {
        return Err(format!("the {} bytes are not a serialized FMU state of this project (bad header)", b.len()));
    }
    let version = le_u32(b, 8);
    if version != SER_VERSION {
        return Err(format!("serialized state format version {version} is not supported (expected {SER_VERSION})"));
    }
    let n = le_u32(b, 12) as usize;
    if n > MAX_GUID_LEN || b.len() < 16 + n + 16 {
        return Err(format!(
            "the serialized state is truncated or its header is corrupt ({} bytes, GUID length {n})",
            b.len()
        ));
    }
    let g = std::str::from_utf8(&b[16..16 + n]).unwrap_or("?");
    if g != guid {
        return Err(format!("the serialized state belongs to GUID {g}, not to this {model} FMU (GUID {guid})"));
    }
    let at = 16 + n;
    let body_len = le_u64(b, at);
    let body = &b[at + 16..];
    if body_len != body.len() as u64 {
        return Err(format!(
            "the serialized state's body has {} bytes but its header says {body_len} (truncated, or bytes appended)",
            body.len()
        ));
    }
    let sum = le_u64(b, at + 8);
    if fnv1a(body) != sum {
        return Err(format!(
            "the serialized state is corrupt: checksum {:016x} of the body does not match {sum:016x} in the header",
            fnv1a(body)
        ));
    }
    match postcard::take_from_bytes(body) {
        Ok((s, [])) => Ok(s),
        Ok((_, rest)) => Err(format!("the serialized state is corrupt: {} bytes after its end", rest.len())),
        Err(e) => Err(format!("the serialized state is corrupt: {e}")),
    }
}
