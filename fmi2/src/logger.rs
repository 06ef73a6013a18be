//! Logging through the importer's callback (FMI 2.0 fmi2CallbackLogger, FMI 3.0
//! fmi3LogMessageCallback with the instanceEnvironment given to fmi3Instantiate*), honouring
//! fmi2SetDebugLogging/fmi3SetDebugLogging.
//!
//! Policy: messages with status Warning, Discard, Error or Fatal are always passed to the
//! importer's logger (a failing call must say why, whatever the debug setting); their category is
//! logStatusWarning/Discard/Error/Fatal. Debug messages (status fmi2OK) of the categories
//! logEvents and logAll are passed only while debug logging is on for that category
//! (fmi2Instantiate's loggingOn, fmi2SetDebugLogging).

use std::ffi::{c_int, CString};

use model_description::LOG_CATEGORIES;

use crate::state_table::Api;
use crate::types::{Fmi2CallbackLogger, Fmi2ComponentEnvironment, Status};
use crate::types3::Fmi3LogMessageCallback;

/// The importer's logger of either version.
#[derive(Clone, Copy)]
pub enum Callback {
    Fmi2(Fmi2CallbackLogger),
    Fmi3(Fmi3LogMessageCallback),
    /// An importer in the same process that drives the instances through the FMI 2.0 functions of
    /// [`crate::ffi`] from Rust ([`crate::ffi::instantiate_in_process`]): it receives the message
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

pub struct Logger {
    callback: Callback,
    env: Fmi2ComponentEnvironment,
    instance_name: CString,
    /// Debug logging enabled per category (index in LOG_CATEGORIES).
    enabled: [bool; 6],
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
    /// instanceEnvironment).
    pub fn with_callback(
        callback: Callback,
        env: *mut std::ffi::c_void,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Logger {
            callback,
            env,
            instance_name: CString::new(instance_name.replace('\0', "")).unwrap_or_default(),
            enabled: [logging_on; 6],
        }
    }

    /// The FMI version of the importer's callback (the names in the messages).
    pub fn api(&self) -> Api {
        self.callback.api()
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("")
    }

    /// Turns debug logging on or off for the given categories (all when empty). Unknown
    /// categories are returned as an error naming them and the accepted ones.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; 6];
            return Ok(());
        }
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return Err(format!("unknown log category \"{c}\"; the categories are {}", known.join(", ")));
                }
            }
        }
        for i in idx {
            self.enabled[i] = on;
        }
        Ok(())
    }

    /// Whether a debug message of this category would be passed on (to skip formatting).
    pub fn debug_enabled(&self, category: &str) -> bool {
        let all = self.enabled[5];
        match LOG_CATEGORIES.iter().position(|(n, _)| *n == category) {
            Some(i) => self.enabled[i] || all,
            None => all,
        }
    }

    /// Logs `message` with `status`; non-OK statuses always reach the importer.
    pub fn log(&self, status: Status, message: &str) {
        let category = status.category();
        if matches!(status, Status::Ok | Status::Pending) && !self.debug_enabled(category) {
            return;
        }
        self.emit(status, category, message);
    }

    /// Logs a debug message (status fmi2OK) of category `category` if enabled.
    pub fn debug(&self, category: &str, message: &str) {
        if self.debug_enabled(category) {
            self.emit(Status::Ok, category, message);
        }
    }

    fn emit(&self, status: Status, category: &str, message: &str) {
        emit_raw(self.callback, self.env, &self.instance_name, status, category, message);
    }
}

/// Calls an importer logger. FMI 2.0: the message is passed as the format string with '%'
/// doubled, so a printf-style logger prints it verbatim and a logger that ignores the varargs sees
/// plain text. FMI 3.0: the message is plain text, passed as it is.
pub(crate) fn emit_raw(
    callback: Callback,
    env: Fmi2ComponentEnvironment,
    instance_name: &CString,
    status: Status,
    category: &str,
    message: &str,
) {
    let cat = CString::new(category).unwrap_or_default();
    match callback {
        Callback::Fmi2(Some(f)) => {
            let msg = CString::new(message.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
            unsafe { f(env, instance_name.as_ptr(), status as c_int, cat.as_ptr(), msg.as_ptr()) }
        }
        Callback::Fmi3(Some(f)) => {
            let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
            unsafe { f(env, status as c_int, cat.as_ptr(), msg.as_ptr()) }
        }
        Callback::InProcess(f) => f(env, &instance_name.to_string_lossy(), status, category, message),
        Callback::Fmi2(None) | Callback::Fmi3(None) => eprintln!(
            "[{}] {} {}: {}",
            instance_name.to_string_lossy(),
            status.name_in(callback.api()),
            category,
            message
        ),
    }
}
