//! Logging through the importer's callback (FMI 2.0 fmi2CallbackLogger, FMI 3.0
//! fmi3LogMessageCallback with the instanceEnvironment given to fmi3Instantiate*), honouring the
//! log categories switched by instantiation's loggingOn and by fmi2SetDebugLogging /
//! fmi3SetDebugLogging.
//!
//! Policy (FMI 3.0 section 2.3.1, `loggingOn` and `logMessage`: "If loggingOn = fmi3False, then
//! any logging is disabled and the logMessage callback function must not be called by the FMU",
//! "logMessage must only be called for log categories that were enabled by calls to
//! fmi3SetDebugLogging or via loggingOn = fmi3True"; FMI 2.0 section 2.1.5: "logger should only be
//! called for log categories that were enabled by a call to fmi2SetDebugLogging or via loggingOn =
//! fmi2True"): a message is passed to the importer only while its category is enabled, or
//! `logAll` ("every message"). A message of status Warning, Discard, Error or Fatal has the
//! category logStatusWarning/Discard/Error/Fatal, a debug message (status OK) logEvents or logAll.
//! Instantiation's loggingOn switches all six categories, fmiXSetDebugLogging the named ones (all
//! when nCategories = 0).
//!
//! One exception, outside the standard and off unless asked for: with the environment variable
//! [`LOG_STATUS_ENV`] = `1` at instantiation, the status categories (logStatusWarning, -Discard,
//! -Error, -Fatal) start on even with loggingOn = false, for masters that instantiate with logging
//! off and do not check the statuses either (Ecos; `fivebar.ssp` sets it around an Ecos run).
//!
//! Whatever the categories, the reason of every call that does not return OK is kept: the last
//! message of the returned status logged (or suppressed) during the call becomes the instance's
//! last message ([`Logger::last_message`], exported as the non-FMI functions
//! `fivebar_fmi2_last_message` / `fivebar_fmi3_last_message`), so an importer that runs with
//! logging off can still ask why a call failed. A call that returns a status without having given
//! its reason gets a message saying so ([`Logger::end_call`]): the standards require one.

use std::cell::{Cell, RefCell};
use std::ffi::{c_int, CString};

use model_description::LOG_CATEGORIES;

use crate::state_table::Api;
use crate::types::fmi3::Fmi3LogMessageCallback;
use crate::types::{Fmi2CallbackLogger, Fmi2ComponentEnvironment, Status};

/// The importer's logger of either version.
#[derive(Clone, Copy)]
pub enum Callback {
    Fmi2(Fmi2CallbackLogger),
    Fmi3(Fmi3LogMessageCallback),
    /// An importer in the same process that drives the instances through the FMI 2.0 functions of
    /// [`crate::abi::fmi2`] from Rust ([`crate::abi::fmi2::instantiate_in_process`]): it receives the message
    /// as text, with the environment pointer given to the logger.
    InProcess(InProcessLogger),
}

/// The logger of an in-process importer: `(env, instance name, status, category, message)`.
pub type InProcessLogger = fn(*mut std::ffi::c_void, &str, Status, &str, &str);

impl Callback {
    pub fn api(self) -> Api {
        match self {
            Callback::Fmi2(_) | Callback::InProcess(_) => Api::Fmi2,
            Callback::Fmi3(_) => Api::Fmi3,
        }
    }
}

/// Index of `logAll` in [`LOG_CATEGORIES`] (every message).
const LOG_ALL: usize = 5;

/// With this environment variable = `1` at instantiation, the status categories start on even
/// with loggingOn = false (not FMI: for masters that neither log nor check statuses).
pub const LOG_STATUS_ENV: &str = "FIVEBAR_FMU_LOG_STATUS";

/// The slot of a non-OK status in the per-call record (Warning, Discard, Error, Fatal).
fn slot(status: Status) -> Option<usize> {
    match status {
        Status::Warning => Some(0),
        Status::Discard => Some(1),
        Status::Error => Some(2),
        Status::Fatal => Some(3),
        Status::Ok | Status::Pending => None,
    }
}

pub struct Logger {
    callback: Callback,
    env: Fmi2ComponentEnvironment,
    instance_name: CString,
    /// Logging enabled per category (index in LOG_CATEGORIES).
    enabled: [bool; 6],
    /// During a call: the last message of each non-OK status, logged or not.
    call: RefCell<[Option<String>; 4]>,
    /// Whether `call` holds a message (most calls log none: nothing to forget then).
    recorded: Cell<bool>,
    /// The reason of the last call that did not return OK: its status and message.
    last: RefCell<(Status, CString)>,
}

// The logger callback and its environment belong to the importer, which promises (FMI 2.0) to
// call an instance from one thread at a time; moving the instance between threads is allowed.
unsafe impl Send for Logger {}

impl Logger {
    pub fn new(
        callback: Fmi2CallbackLogger,
        env: Fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Self::with_callback(Callback::Fmi2(callback), env, instance_name, logging_on)
    }

    /// A logger calling `callback` with `env` (the FMI 2.0 componentEnvironment or the FMI 3.0
    /// instanceEnvironment); `logging_on` enables all categories or none (but see
    /// [`LOG_STATUS_ENV`]).
    pub fn with_callback(
        callback: Callback,
        env: *mut std::ffi::c_void,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let mut enabled = [logging_on; 6];
        if !logging_on && std::env::var_os(LOG_STATUS_ENV).is_some_and(|v| v == "1") {
            enabled[1..5].fill(true);
        }
        Logger {
            callback,
            env,
            instance_name: CString::new(instance_name.replace('\0', "")).unwrap_or_default(),
            enabled,
            call: RefCell::new(Default::default()),
            recorded: Cell::new(false),
            last: RefCell::new((Status::Ok, CString::default())),
        }
    }

    /// The FMI version of the importer's callback (the names in the messages).
    pub fn api(&self) -> Api {
        self.callback.api()
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("")
    }

    /// Turns logging on or off for the given categories (all when empty). Unknown categories are
    /// returned as an error naming them and the accepted ones, and nothing is changed. A
    /// category may be named more than once.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        let mut which = [categories.is_empty(); 6];
        for c in categories {
            which[category_index(c)?] = true;
        }
        self.set_categories(on, which);
        Ok(())
    }

    /// Turns logging on or off for the categories `which` marks (indices of LOG_CATEGORIES).
    pub fn set_categories(&mut self, on: bool, which: [bool; 6]) {
        for (e, w) in self.enabled.iter_mut().zip(which) {
            if w {
                *e = on;
            }
        }
    }

    /// Whether a message of this category would be passed on (to skip formatting debug output).
    pub fn debug_enabled(&self, category: &str) -> bool {
        let all = self.enabled[LOG_ALL];
        match LOG_CATEGORIES.iter().position(|(n, _)| *n == category) {
            Some(i) => self.enabled[i] || all,
            None => all,
        }
    }

    /// Whether the importer's callback is called for anything at all.
    pub fn any_enabled(&self) -> bool {
        self.enabled.iter().any(|&e| e)
    }

    /// Logs `message` with `status` in the category of the status, if that category is enabled;
    /// a non-OK message is kept for [`Logger::end_call`] either way.
    pub fn log(&self, status: Status, message: &str) {
        if let Some(k) = slot(status) {
            self.call.borrow_mut()[k] = Some(message.to_string());
            self.recorded.set(true);
        }
        let category = status.category();
        if self.debug_enabled(category) {
            self.emit(status, category, message);
        }
    }

    /// Logs a debug message (status fmi2OK) of category `category` if enabled.
    pub fn debug(&self, category: &str, message: &str) {
        if self.debug_enabled(category) {
            self.emit(Status::Ok, category, message);
        }
    }

    /// The start of a call on the instance: forgets the messages of the previous call.
    pub fn begin_call(&self) {
        if self.recorded.replace(false) {
            *self.call.borrow_mut() = Default::default();
        }
    }

    /// The end of a call of `function` that returns `status`: a non-OK status makes the last
    /// message of that status the instance's last message. A call that logged none gets one that
    /// says so (the standards require a reason for every non-OK status).
    pub fn end_call(&self, function: &str, status: Status) {
        let Some(k) = slot(status) else { return };
        let recorded = self.call.borrow()[k].clone();
        let message = match recorded {
            Some(m) => m,
            None => {
                let m = format!(
                    "{function} returned {} without logging its reason (a defect of this FMU; please report it)",
                    status.name_in(self.api())
                );
                self.log(status, &m);
                m
            }
        };
        *self.last.borrow_mut() = (status, CString::new(message.replace('\0', " ")).unwrap_or_default());
    }

    /// The status and reason of the last call that did not return OK (fmi2OK and "" if none did).
    /// The pointer stays valid until the next call on the instance.
    pub fn last_message(&self) -> (Status, *const std::ffi::c_char) {
        let last = self.last.borrow();
        (last.0, last.1.as_ptr())
    }

    fn emit(&self, status: Status, category: &str, message: &str) {
        emit_raw(self.callback, self.env, &self.instance_name, status, category, message);
    }
}

/// The index in [`LOG_CATEGORIES`] of category `c`, or the message naming it and the known ones.
pub fn category_index(c: &str) -> Result<usize, String> {
    LOG_CATEGORIES.iter().position(|(n, _)| *n == c).ok_or_else(|| {
        let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
        format!("unknown log category \"{c}\"; the categories are {}", known.join(", "))
    })
}

/// Calls an importer logger. Both versions: '#' is the escape character of variable references
/// (FMI 2.0 section 2.1.5, FMI 3.0 section 2.3.1: "If the character # shall be included in the
/// message, it has to be prefixed with #"), so every '#' is doubled. FMI 2.0: the message is
/// passed as the format string with '%' doubled, so a printf-style logger prints it verbatim and a
/// logger that ignores the varargs sees plain text. FMI 3.0: no format string.
pub(crate) fn emit_raw(
    callback: Callback,
    env: Fmi2ComponentEnvironment,
    instance_name: &CString,
    status: Status,
    category: &str,
    message: &str,
) {
    let plain = message.replace('\0', " ");
    // An importer in this process takes the plain text (no variable references to expand).
    if let Callback::InProcess(f) = callback {
        return f(env, &instance_name.to_string_lossy(), status, category, &plain);
    }
    let cat = CString::new(category).unwrap_or_default();
    let message = plain.replace('#', "##");
    match callback {
        Callback::Fmi2(Some(f)) => {
            let msg = CString::new(message.replace('%', "%%")).unwrap_or_default();
            unsafe { f(env, instance_name.as_ptr(), status as c_int, cat.as_ptr(), msg.as_ptr()) }
        }
        Callback::Fmi3(Some(f)) => {
            let msg = CString::new(message).unwrap_or_default();
            unsafe { f(env, status as c_int, cat.as_ptr(), msg.as_ptr()) }
        }
        Callback::InProcess(_) => {}
        Callback::Fmi2(None) | Callback::Fmi3(None) => eprintln!(
            "[{}] {} {}: {}",
            instance_name.to_string_lossy(),
            status.name_in(callback.api()),
            category,
            message
        ),
    }
}
