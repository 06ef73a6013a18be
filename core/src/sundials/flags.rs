//! Names of SUNDIALS return flags, and the typed error ([`SolverError`]) a failing call becomes.

use std::ffi::c_int;
use std::fmt;

/// A SUNDIALS call that returned a negative flag: the function, the flag and its name, and the
/// integrator's time when it failed (NaN when there is none, e.g. during set-up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverError {
    pub function: &'static str,
    pub flag: i32,
    pub flag_name: &'static str,
    pub t: f64,
}

impl fmt::Display for SolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let SolverError { function, flag, flag_name, t } = self;
        write!(f, "SUNDIALS {function} failed at t = {t} s with {flag_name} ({flag})")
    }
}

impl std::error::Error for SolverError {}

/// Name of an IDA return flag (`IDASolve`, `IDAInit`, `IDASet*`, ...).
pub fn ida_flag_name(flag: i32) -> &'static str {
    match flag {
        0 => "IDA_SUCCESS",
        1 => "IDA_TSTOP_RETURN",
        2 => "IDA_ROOT_RETURN",
        99 => "IDA_WARNING",
        -1 => "IDA_TOO_MUCH_WORK",
        -2 => "IDA_TOO_MUCH_ACC",
        -3 => "IDA_ERR_FAIL",
        -4 => "IDA_CONV_FAIL",
        -5 => "IDA_LINIT_FAIL",
        -6 => "IDA_LSETUP_FAIL",
        -7 => "IDA_LSOLVE_FAIL",
        -8 => "IDA_RES_FAIL",
        -9 => "IDA_REP_RES_ERR",
        -10 => "IDA_RTFUNC_FAIL",
        -11 => "IDA_CONSTR_FAIL",
        -12 => "IDA_FIRST_RES_FAIL",
        -13 => "IDA_LINESEARCH_FAIL",
        -14 => "IDA_NO_RECOVERY",
        -15 => "IDA_NLS_INIT_FAIL",
        -16 => "IDA_NLS_SETUP_FAIL",
        -17 => "IDA_NLS_FAIL",
        -20 => "IDA_MEM_NULL",
        -21 => "IDA_MEM_FAIL",
        -22 => "IDA_ILL_INPUT",
        -23 => "IDA_NO_MALLOC",
        -24 => "IDA_BAD_EWT",
        -25 => "IDA_BAD_K",
        -26 => "IDA_BAD_T",
        -27 => "IDA_BAD_DKY",
        -28 => "IDA_VECTOROP_ERR",
        -29 => "IDA_CONTEXT_ERR",
        -99 => "IDA_UNRECOGNIZED_ERROR",
        _ => "IDA_UNKNOWN_FLAG",
    }
}

/// Name of a linear-solver-interface flag (`IDASetLinearSolver`, `CVodeSetJacFn`, ...);
/// Name of a flag of IDA's linear solver interface (`IDASetLinearSolver`, `IDASetJacFn`).
pub fn ls_flag_name(flag: i32) -> &'static str {
    match flag {
        0 => "IDALS_SUCCESS",
        -1 => "IDALS_MEM_NULL",
        -2 => "IDALS_LMEM_NULL",
        -3 => "IDALS_ILL_INPUT",
        -4 => "IDALS_MEM_FAIL",
        -5 => "IDALS_PMEM_NULL",
        -6 => "IDALS_JACFUNC_UNRECVR",
        -7 => "IDALS_JACFUNC_RECVR",
        -8 => "IDALS_SUNMAT_FAIL",
        -9 => "IDALS_SUNLS_FAIL",
        _ => "IDALS_UNKNOWN_FLAG",
    }
}

pub(crate) fn solver_error(function: &'static str, flag: i32, flag_name: &'static str, t: f64) -> SolverError {
    SolverError { function, flag, flag_name, t }
}

/// `Ok(flag)` for flag ≥ 0, else the typed error naming the flag by `name_of`.
#[inline]
pub(crate) fn check_flag(
    function: &'static str,
    flag: c_int,
    t: f64,
    name_of: fn(i32) -> &'static str,
) -> Result<c_int, SolverError> {
    if flag < 0 {
        Err(solver_error(function, flag, name_of(flag), t))
    } else {
        Ok(flag)
    }
}

#[inline]
pub(crate) fn check_ida(function: &'static str, flag: c_int, t: f64) -> Result<c_int, SolverError> {
    check_flag(function, flag, t, ida_flag_name)
}

#[inline]
pub(crate) fn check_ls(function: &'static str, flag: c_int) -> Result<(), SolverError> {
    if flag < 0 {
        Err(solver_error(function, flag, ls_flag_name(flag), f64::NAN))
    } else {
        Ok(())
    }
}

pub(crate) fn null_error(function: &'static str) -> SolverError {
    solver_error(function, -1, "NULL_RETURN", f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sundials_sys as sys;

    #[test]
    fn flag_names() {
        assert_eq!(ida_flag_name(sys::IDA_CONV_FAIL), "IDA_CONV_FAIL");
        assert_eq!(ls_flag_name(sys::IDALS_ILL_INPUT), "IDALS_ILL_INPUT");
    }
}
