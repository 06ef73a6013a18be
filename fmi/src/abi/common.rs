//! What the C functions of both FMI versions and both interfaces share: the component behind the
//! C pointer (`Component`), the one entry of every call (`with_api`: the pointer check,
//! `catch_unwind`, the state table, the end of the instance after an error), the argument
//! views, the model selection by GUID / instantiation token, and the bodies that differ between
//! the versions only in their names (debug logging, FMU states, the unsupported functions).
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI functions it serves: pointer arguments are
//! NULL or valid for the given lengths, and an instance is used by one thread at a time. NULL and
//! foreign instances are detected and refused.
#![allow(clippy::missing_safety_doc)]

use std::any::Any;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

use crate::instance::{Erased, ModelEntry};
use crate::model::ModelSpec;
use crate::state_table::{Api, Call};
use crate::types::*;

const COMPONENT_MAGIC: u64 = 0x4642_4d55_3230_4332; // "FBMU20C2"

/// What an fmi2Component (and an fmi3Instance) points to.
#[repr(C)]
pub(crate) struct Component {
    pub(crate) magic: u64,
    pub(crate) inner: Box<dyn Erased>,
}

impl Component {
    /// A new instance behind a C pointer, freed by [`free_instance`].
    pub(crate) fn into_raw(inner: Box<dyn Erased>) -> *mut c_void {
        Box::into_raw(Box::new(Component { magic: COMPONENT_MAGIC, inner })) as *mut c_void
    }
}

pub(crate) fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

#[inline]
pub(crate) unsafe fn component<'a>(c: Fmi2Component) -> Option<&'a mut Component> {
    if c.is_null() {
        return None;
    }
    let comp = &mut *(c as *mut Component);
    if comp.magic != COMPONENT_MAGIC {
        return None;
    }
    Some(comp)
}

/// [`with_checked`] for the functions of `api` (the name in the messages without an instance).
#[inline]
pub(crate) unsafe fn with_api<F>(api: Api, c: *mut c_void, call: Call, check: bool, body: F) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    with_api_as(api, c, call, call.name_in(api), check, body)
}

/// [`with_api`] for `function`, one of several functions sharing the row `call` (the messages
/// name `function`).
#[inline]
pub(crate) unsafe fn with_api_as<F>(
    api: Api,
    c: *mut c_void,
    call: Call,
    function: &str,
    check: bool,
    body: F,
) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    let Some(comp) = component(c) else {
        let what = if api == Api::Fmi2 { "fmi2Component" } else { "fmi3Instance" };
        eprintln!("{function}: the {what} is NULL or not an instance of this FMU");
        return Status::Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let inst = comp.inner.as_mut();
        inst.logger().begin_call();
        let status = match check.then(|| inst.check_call_as(call, function)) {
            Some(Err(s)) => s,
            _ => body(inst),
        };
        end_call(inst, function, status);
        status
    }));
    match r {
        Ok(s) => s,
        Err(p) => {
            let msg = panic_text(p.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                comp.inner.logger().log(Status::Error, &format!("{function}: internal error (panic): {msg}"));
                end_call(comp.inner.as_mut(), function, Status::Error);
            }));
            Status::Error
        }
    }
}

/// After a call of `function` that returns `status`: an error ends the instance (FMI 2.0 section
/// 2.1.3, the error state; FMI 3.0 section 2.3.1, Terminated), and the reason of a non-OK status
/// becomes the instance's last message.
#[inline]
fn end_call(inst: &mut dyn Erased, function: &str, status: Status) {
    if status >= Status::Error {
        inst.poison();
    }
    inst.logger().end_call(function, status);
}

/// `fivebar_fmi2_last_message` / `fivebar_fmi3_last_message`: the reason of the last call on the
/// instance behind `c` that did not return OK, and its status into `*status` (if not NULL).
pub unsafe fn last_message(c: *mut c_void, status: *mut c_int) -> *const c_char {
    let Some(comp) = component(c) else { return std::ptr::null() };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let (st, msg) = comp.inner.logger().last_message();
        if !status.is_null() {
            *status = st as c_int;
        }
        msg
    }));
    r.unwrap_or(std::ptr::null())
}

pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

pub(crate) fn null_arg(inst: &dyn Erased, function: &str, what: &str) -> Status {
    inst.fail(Status::Error, function, &format!("argument {what} is NULL while its length is > 0"))
}

pub(crate) unsafe fn cstr(p: Fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        Some(CStr::from_ptr(p).to_string_lossy().into_owned())
    }
}

/// The file name (without extension) of the shared library this code is in: the FMU's
/// modelIdentifier when loaded from an FMU.
pub fn own_library_stem() -> Option<String> {
    #[cfg(unix)]
    unsafe {
        let mut info: libc::Dl_info = std::mem::zeroed();
        let addr = own_library_stem as *const c_void;
        if libc::dladdr(addr, &mut info) != 0 && !info.dli_fname.is_null() {
            let path = CStr::from_ptr(info.dli_fname).to_string_lossy().into_owned();
            let file = path.rsplit('/').next().unwrap_or(&path).to_string();
            return Some(file.split('.').next().unwrap_or(&file).to_string());
        }
    }
    None
}

/// `instanceName` "must be non-empty (in other words, must have at least one character that is no
/// white space)" (FMI 2.0 section 2.1.5; FMI 3.0 section 2.3.1 alike).
pub(crate) fn check_instance_name(name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err(format!(
            "instanceName = \"{name}\" is empty or only white space; it must have at least one character that is not white space"
        ));
    }
    Ok(())
}

/// The model of `models` whose GUID is `guid` (`what` names the argument in messages: fmuGUID,
/// instantiationToken), or why there is none.
pub(crate) fn select_model<'a>(models: &'a [ModelEntry], guid: &str, what: &str) -> Result<&'a ModelEntry, String> {
    // Loaded as <modelIdentifier>.so (from an FMU), the binary instantiates that model only;
    // loaded under another name (the cargo build's lib*.so) it serves all of its models.
    let stem = own_library_stem();
    let own = models.iter().find(|m| Some((m.spec)().info.model_identifier) == stem.as_deref());
    if let (Some(own), Some(other)) = (own, models.iter().find(|m| (m.spec)().guid == guid)) {
        let (o, x) = ((own.spec)(), (other.spec)());
        if o.guid != x.guid {
            return Err(format!(
                "{what} {guid} is the GUID of {}, but this binary was loaded as {} and instantiates only {} (GUID {}); use the {}.fmu",
                x.info.model_identifier, o.info.model_identifier, o.info.model_identifier, o.guid, x.info.model_identifier
            ));
        }
    }
    let Some(entry) = models.iter().find(|m| (m.spec)().guid == guid) else {
        let expected: Vec<String> =
            match models.iter().find(|m| Some((m.spec)().info.model_identifier) == stem.as_deref()) {
                Some(m) => vec![format!("{} expects GUID {}", (m.spec)().info.model_identifier, (m.spec)().guid)],
                None => models
                    .iter()
                    .map(|m| format!("{}: {}", (m.spec)().info.model_identifier, (m.spec)().guid))
                    .collect(),
            };
        return Err(format!(
            "{what} {guid} does not match this binary ({}); the modelDescription.xml and the binary come from different builds",
            expected.join("; ")
        ));
    };
    Ok(entry)
}

pub unsafe fn free_instance(c: Fmi2Component) {
    if component(c).is_none() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let comp = c as *mut Component;
        (*comp).magic = 0;
        drop(Box::from_raw(comp));
    }));
}

/// The body of the function of `api`.
pub unsafe fn set_debug_logging(api: Api, c: *mut c_void, on: bool, n: usize, cats: *const Fmi2String) -> Status {
    let f = Call::SetDebugLogging.name_in(api);
    with_api(api, c, Call::SetDebugLogging, true, |inst| {
        if let Err(s) = inst.check_len(f, "nCategories", n) {
            return s;
        }
        let Some(cats) = slice(cats, n) else { return null_arg(inst, f, "categories") };
        // Each category once (a category may be named repeatedly): no more than the six names
        // are kept, whatever the count.
        let mut names: Vec<String> = Vec::new();
        for (k, &p) in cats.iter().enumerate() {
            if p.is_null() {
                return inst.fail(Status::Error, f, &format!("categories[{k}] is NULL"));
            }
            let name = CStr::from_ptr(p).to_string_lossy();
            if let Err(e) = crate::logger::category_index(&name) {
                return inst.fail(Status::Error, f, &e);
            }
            if !names.iter().any(|x| *x == name) {
                names.push(name.into_owned());
            }
        }
        inst.set_debug_logging(on, &names)
    })
}

/// The functions that are the same call of the instance in FMI 2.0 and 3.0 (`api`): one line
/// each, `function: state-table row`.
macro_rules! plain_calls {
    ($api:expr; $($fname:ident: $call:ident;)*) => {$(
        pub unsafe fn $fname(c: *mut std::ffi::c_void) -> Status {
            $crate::abi::common::with_api($api, c, Call::$call, true, |inst| inst.$fname())
        }
    )*};
}
pub(crate) use plain_calls;

/// The values argument of a get (`*mut T`, written) or of a set (`*const T`, read).
pub(crate) trait ValuesArg: Copy {
    type View<'a>
    where
        Self: 'a;
    /// A get is checked against the state table first; a set leaves that to the layer, whose
    /// refusal names the variable that could not be set.
    const GET: bool;
    /// The `n` values, `None` for a NULL pointer with `n > 0`.
    unsafe fn view<'a>(self, n: usize) -> Option<Self::View<'a>>;
}

impl<T> ValuesArg for *mut T {
    type View<'a>
        = &'a mut [T]
    where
        T: 'a;
    const GET: bool = true;
    unsafe fn view<'a>(self, n: usize) -> Option<&'a mut [T]> {
        slice_mut(self, n)
    }
}

impl<T> ValuesArg for *const T {
    type View<'a>
        = &'a [T]
    where
        T: 'a;
    const GET: bool = false;
    unsafe fn view<'a>(self, n: usize) -> Option<&'a [T]> {
        slice(self, n)
    }
}

/// The body of the function of `api`.
pub unsafe fn get_fmu_state(api: Api, c: *mut c_void, s: *mut Fmi2FmuState) -> Status {
    state_arg(api, c, Call::GetFmuState, s, |inst, s| inst.get_fmu_state(s))
}

/// GetFMUstate, FreeFMUstate and DeSerializeFMUstate of `api`: `body` on the state behind the
/// non-NULL `s`.
unsafe fn state_arg(
    api: Api,
    c: *mut c_void,
    call: Call,
    s: *mut Fmi2FmuState,
    body: impl FnOnce(&mut dyn Erased, &mut Fmi2FmuState) -> Status,
) -> Status {
    let f = call.name_in(api);
    with_api(api, c, call, true, |inst| {
        if s.is_null() {
            return inst.fail(Status::Error, f, "argument FMUstate is NULL");
        }
        body(inst, &mut *s)
    })
}

/// The body of the function of `api`.
pub unsafe fn set_fmu_state(api: Api, c: *mut c_void, s: Fmi2FmuState) -> Status {
    with_api(api, c, Call::SetFmuState, true, |inst| inst.set_fmu_state(s))
}

/// The body of the function of `api`.
pub unsafe fn free_fmu_state(api: Api, c: *mut c_void, s: *mut Fmi2FmuState) -> Status {
    state_arg(api, c, Call::FreeFmuState, s, |inst, s| inst.free_fmu_state(s))
}

/// The body of the function of `api`.
pub unsafe fn serialized_fmu_state_size(api: Api, c: *mut c_void, s: Fmi2FmuState, size: *mut usize) -> Status {
    let f = Call::SerializedFmuStateSize.name_in(api);
    with_api(api, c, Call::SerializedFmuStateSize, true, |inst| {
        if size.is_null() {
            return inst.fail(Status::Error, f, "argument size is NULL");
        }
        match inst.serialized_size(s) {
            Ok(n) => {
                *size = n;
                Status::Ok
            }
            Err(st) => st,
        }
    })
}

/// The body of the function of `api`.
pub unsafe fn serialize_fmu_state(api: Api, c: *mut c_void, s: Fmi2FmuState, bytes: *mut u8, size: usize) -> Status {
    let f = Call::SerializeFmuState.name_in(api);
    with_api(api, c, Call::SerializeFmuState, true, |inst| {
        let Some(out) = slice_mut(bytes, size) else { return null_arg(inst, f, "serializedState") };
        inst.serialize(s, out)
    })
}

/// The body of the function of `api`.
pub unsafe fn deserialize_fmu_state(
    api: Api,
    c: *mut c_void,
    bytes: *const u8,
    size: usize,
    s: *mut Fmi2FmuState,
) -> Status {
    let f = Call::DeSerializeFmuState.name_in(api);
    state_arg(api, c, Call::DeSerializeFmuState, s, |inst, s| match slice(bytes, size) {
        Some(b) => inst.deserialize(b, s),
        None => null_arg(inst, f, "serializedState"),
    })
}

/// [`unsupported`] for the functions of `api`.
pub unsafe fn unsupported(api: Api, c: *mut c_void, call: Call, why: &str) -> Status {
    with_api(api, c, call, true, |inst| inst.fail(Status::Error, call.name_in(api), &format!("not supported: {why}")))
}

/// The texts of the models of one FMI version, made once.
type Texts = OnceLock<Vec<Vec<(&'static str, CString)>>>;

/// `fivebar_model_text`: the text `key` of model `index` in FMI version `fmi`, for a library
/// that exports the versions `versions`; NULL for an index past the last model, a version not
/// exported, an unknown key or a NULL key. The texts are made once per version, from the same
/// table the FMI functions use.
///
/// # Safety
/// `key` is NULL or a NUL-terminated string.
pub unsafe fn model_text(
    versions: &[c_int],
    models: &[ModelEntry],
    fmi: c_int,
    index: c_int,
    key: *const c_char,
) -> *const c_char {
    static TEXTS: [Texts; 2] = [OnceLock::new(), OnceLock::new()];
    let r = catch_unwind(AssertUnwindSafe(|| {
        let slot = match fmi {
            2 | 3 if versions.contains(&fmi) => &TEXTS[(fmi - 2) as usize],
            _ => return std::ptr::null(),
        };
        let Some(key) = cstr(key) else { return std::ptr::null() };
        let all = slot.get_or_init(|| models.iter().map(|m| texts_of((m.spec)(), fmi)).collect());
        let model = usize::try_from(index).ok().and_then(|i| all.get(i));
        let text = model.and_then(|t| t.iter().find(|(k, _)| *k == key));
        text.map_or(std::ptr::null(), |(_, c)| c.as_ptr())
    }));
    r.unwrap_or(std::ptr::null())
}

/// The texts of one model in FMI version `fmi` (2 or 3), by key. A description that cannot be
/// written is an XML comment with the reason, which packaging reports.
fn texts_of(s: &ModelSpec, fmi: c_int) -> Vec<(&'static str, CString)> {
    let c = |x: String| CString::new(x.replace('\0', "")).unwrap_or_default();
    let xml = if fmi == 2 { s.info.to_xml() } else { s.info.to_xml3() };
    let mut t = vec![
        ("modelIdentifier", c(s.info.model_identifier.to_string())),
        ("guid", c(s.guid.clone())),
        ("modelDescription.xml", c(xml.unwrap_or_else(|e| format!("<!-- {e} -->")))),
        ("documentation/index.html", c(if fmi == 2 { s.info.to_html() } else { s.info.to_html_for(3) })),
    ];
    if fmi == 2 {
        t.push(("variables.md", c(s.info.to_markdown())));
    }
    t
}
