//! RAII owners of a `SUNContext`, serial `N_Vector`s and a dense `SUNMatrix`, and the view of a
//! dense matrix that a Jacobian callback fills ([`DenseMut`]).
//!
//! SUNDIALS' default error handler prints to stderr; the [`Context`] replaces it with one that
//! records the last message ([`Context::last_error_message`]), so that an FMU stays silent and
//! can forward the text to its logger. Every SUNDIALS object keeps a pointer to its context, so
//! each wrapper holds an `Rc<Context>` and the context is freed last.

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::rc::Rc;

use sundials_sys as sys;

use super::flags::{null_error, solver_error, SolverError};

/// Owner of a `SUNContext` whose error handler records the last message instead of printing it.
pub struct Context {
    ptr: sys::SUNContext,
    last_error: Box<RefCell<String>>,
}

unsafe extern "C" fn record_error(
    line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    err_code: sys::SUNErrCode,
    err_user_data: *mut c_void,
    _sunctx: sys::SUNContext,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if err_user_data.is_null() {
            return;
        }
        let sink = &*(err_user_data as *const RefCell<String>);
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        if let Ok(mut s) = sink.try_borrow_mut() {
            *s = format!("{} (line {line}, code {err_code}): {}", text(func), text(msg));
        }
    }));
}

impl Context {
    pub fn new() -> Result<Rc<Self>, SolverError> {
        let mut ptr: sys::SUNContext = ptr::null_mut();
        // SAFETY: plain FFI constructor; SUN_COMM_NULL as there is no MPI.
        let flag = unsafe { sys::SUNContext_Create(sys::SUN_COMM_NULL, &mut ptr) };
        if flag != 0 || ptr.is_null() {
            return Err(solver_error("SUNContext_Create", flag, "SUN_ERR_CONTEXT_CREATE", f64::NAN));
        }
        let last_error = Box::new(RefCell::new(String::new()));
        // SAFETY: ptr is a valid context; the sink outlives it (freed after SUNContext_Free).
        unsafe {
            sys::SUNContext_ClearErrHandlers(ptr);
            sys::SUNContext_PushErrHandler(
                ptr,
                Some(record_error),
                &*last_error as *const RefCell<String> as *mut c_void,
            );
        }
        Ok(Rc::new(Context { ptr, last_error }))
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNContext {
        self.ptr
    }

    /// The last error message reported by SUNDIALS through this context (empty if none).
    pub fn last_error_message(&self) -> String {
        self.last_error.borrow().clone()
    }

    pub fn clear_error_message(&self) {
        self.last_error.borrow_mut().clear();
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: every object created with this context holds an Rc to it, so none is alive.
        unsafe {
            sys::SUNContext_Free(&mut self.ptr);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// N_Vector, dense SUNMatrix, dense SUNLinearSolver
// ---------------------------------------------------------------------------------------------

/// A serial `N_Vector` of fixed length.
pub struct NVector {
    ptr: sys::N_Vector,
    len: usize,
    pub(super) _ctx: Rc<Context>,
}

impl NVector {
    pub fn new(ctx: &Rc<Context>, len: usize) -> Result<Self, SolverError> {
        // SAFETY: FFI constructor with a valid context.
        let ptr = unsafe { sys::N_VNew_Serial(len as sys::sunindextype, ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("N_VNew_Serial"));
        }
        let mut v = NVector { ptr, len, _ctx: ctx.clone() };
        v.as_mut_slice().fill(0.0);
        Ok(v)
    }

    pub fn from_slice(ctx: &Rc<Context>, data: &[f64]) -> Result<Self, SolverError> {
        let mut v = Self::new(ctx, data.len())?;
        v.as_mut_slice().copy_from_slice(data);
        Ok(v)
    }

    #[inline]
    pub fn as_raw(&self) -> sys::N_Vector {
        self.ptr
    }

    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        // SAFETY: a serial vector owns `len` contiguous reals.
        unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(self.ptr), self.len) }
    }

    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: as above, and &mut self guarantees exclusive access.
        unsafe { std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(self.ptr), self.len) }
    }
}

impl Drop for NVector {
    fn drop(&mut self) {
        // SAFETY: we own the vector.
        unsafe { sys::N_VDestroy(self.ptr) }
    }
}

/// A dense `SUNMatrix` (column-major).
pub struct DenseMatrix {
    ptr: sys::SUNMatrix,
    _ctx: Rc<Context>,
}

impl DenseMatrix {
    pub fn new(ctx: &Rc<Context>, rows: usize, cols: usize) -> Result<Self, SolverError> {
        // SAFETY: FFI constructor with a valid context.
        let ptr = unsafe { sys::SUNDenseMatrix(rows as sys::sunindextype, cols as sys::sunindextype, ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("SUNDenseMatrix"));
        }
        Ok(DenseMatrix { ptr, _ctx: ctx.clone() })
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNMatrix {
        self.ptr
    }
}

impl Drop for DenseMatrix {
    fn drop(&mut self) {
        // SAFETY: we own the matrix.
        unsafe { sys::SUNMatDestroy(self.ptr) }
    }
}

/// A mutable view of a dense `n × n` matrix handed to a Jacobian callback (column-major).
pub struct DenseMut<'a> {
    data: &'a mut [f64],
    n: usize,
}

impl<'a> DenseMut<'a> {
    /// Wraps a column-major `n × n` array.
    pub fn new(data: &'a mut [f64], n: usize) -> Self {
        assert_eq!(data.len(), n * n);
        DenseMut { data, n }
    }
    #[inline]
    pub fn n(&self) -> usize {
        self.n
    }
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[j * self.n + i] = v;
    }
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        self.data[j * self.n + i] += v;
    }
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.n + i]
    }
    #[inline]
    pub fn zero(&mut self) {
        self.data.fill(0.0);
    }
}
