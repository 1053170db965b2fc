//! Result codes, the thread's last error message, and the guard every entry
//! point runs its body in (panics caught, turned into [`sgp_result::SGP_PANIC`]).
//!
//! The message of the last failed call is kept per thread in a fixed buffer
//! (no allocation, even on an error path): [`sgp_last_error`] copies it out.
//! One message per thread rather than per handle because the calls that
//! fail most usefully (loading a model, connecting) have no handle yet, and
//! because every handle is used by one thread at a time anyway.

use std::cell::{Cell, RefCell};
use std::ffi::c_char;
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a call of the C API did: `SGP_OK` (0), or why it failed. The
/// message of a failure, when there is more to say (the file, line and key
/// of a bad platform TOML; the service of a daemon gone), is in
/// [`sgp_last_error`]. The values are stable: new codes are only added at
/// the end.
#[allow(non_camel_case_types)]
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum sgp_result {
    /// Success.
    SGP_OK = 0,
    /// A pointer argument that may not be NULL was NULL.
    SGP_NULL_ARGUMENT = 1,
    /// A count is out of range: a window of 0 or more than `SGP_WINDOW`
    /// samples, or an output buffer shorter than the answers.
    SGP_BAD_LENGTH = 2,
    /// An argument has a value the call does not take: an unknown request
    /// kind or flag bits, both forward-kinematics start flags, an unknown
    /// wait mode or case number, a string that is not UTF-8.
    SGP_BAD_ARGUMENT = 3,
    /// A panic inside the library (a bug): caught at the boundary. The
    /// handle it happened on should be freed.
    SGP_PANIC = 4,
    /// The platform file could not be read.
    SGP_PLATFORM_READ = 5,
    /// The platform TOML is not TOML, or a key is missing, unknown or of
    /// the wrong type (the message names line, column and key).
    SGP_PLATFORM_SYNTAX = 6,
    /// The platform TOML parsed, but its values make no valid platform
    /// (the message names the line and the key).
    SGP_PLATFORM_INVALID = 7,
    /// The platform file's `format` is not one this build reads.
    SGP_PLATFORM_FORMAT = 8,
    /// Neither a built-in platform name nor a readable `.toml` file.
    SGP_UNKNOWN_PLATFORM = 9,
    /// No daemon serves the service (none appeared within the connect timeout).
    SGP_NO_DAEMON = 10,
    /// The daemon speaks another wire layout or has other service settings.
    SGP_INCOMPATIBLE = 11,
    /// The daemon runs another iceoryx2 version.
    SGP_VERSION_MISMATCH = 12,
    /// The daemon already serves its maximum number of clients.
    SGP_TOO_MANY_CLIENTS = 13,
    /// The daemon serves another platform than the one required.
    SGP_PLATFORM_MISMATCH = 14,
    /// A platform is required, and the daemon names none (`sgpd --echo`,
    /// another build); also `sgp_client_platform_hash` of such a daemon.
    SGP_PLATFORM_UNKNOWN = 15,
    /// The daemon process is gone (dead, or no server on the service):
    /// `sgp_client_reconnect` once it is back.
    SGP_DAEMON_GONE = 16,
    /// No answer within the timeout, and the daemon is alive.
    SGP_TIMEOUT = 17,
    /// `SGP_MAX_IN_FLIGHT` requests are already in flight.
    SGP_TOO_MANY_IN_FLIGHT = 18,
    /// No such request in flight (a wait for a sequence number not sent,
    /// or already answered).
    SGP_NOTHING_IN_FLIGHT = 19,
    /// `sgp_client_poll`: no answer has arrived yet.
    SGP_NOT_READY = 20,
    /// An answer did not match its request (never expected; reported, not used).
    SGP_PROTOCOL_ERROR = 21,
    /// iceoryx2 failed (a node, port or shared-memory slot could not be had).
    SGP_IPC_ERROR = 22,
    /// A client was used (or freed) on another thread than the one that connected it.
    SGP_WRONG_THREAD = 23,
    /// `sgp_retime_run`, `sgp_retime_samples`: the output buffer holds fewer
    /// samples than the timing has; `*count` is the number needed (the
    /// timing is kept in the handle: `sgp_retime_samples` copies it out
    /// without computing it again).
    SGP_BUFFER_TOO_SMALL = 24,
    /// Retime: neither a force nor a speed limit (the fastest timing would be instantaneous).
    SGP_RETIME_NO_LIMITS = 25,
    /// Retime: a force range that is not finite min < max, or a speed limit not finite > 0.
    SGP_RETIME_BAD_LIMIT = 26,
    /// Retime: a grid of fewer than 2 points.
    SGP_RETIME_GRID_TOO_SMALL = 27,
    /// Retime: an output sampling period that is not finite > 0.
    SGP_RETIME_BAD_PERIOD = 28,
    /// A path's rows: fewer than two, a t that does not increase, or a
    /// number not finite (the message and `*row` name the 1-based row).
    SGP_PATH_INVALID = 29,
    /// Retime: the path passes a pose no timing can serve (the solver's
    /// status and the grid point in the report's `failure`).
    SGP_RETIME_POSE = 30,
    /// Retime: the path breaks a geometric limit (joint bend, limb
    /// distance: the limit's kind, the limb and the grid point in the
    /// report's `failure`).
    SGP_RETIME_GEOMETRY = 31,
    /// Retime: no timing keeps the forces and speeds within the limits
    /// (from the grid point in the report's `failure`).
    SGP_RETIME_INFEASIBLE = 32,
    /// Retime: the sampled motion still exceeded a limit after the last
    /// round of tightening (the excess in the report's `failure`).
    SGP_RETIME_NOT_VERIFIED = 33,
}

impl sgp_result {
    /// Every code, in value order.
    pub fn all() -> &'static [sgp_result] {
        &Self::ALL
    }

    const ALL: [sgp_result; 34] = [
        Self::SGP_OK,
        Self::SGP_NULL_ARGUMENT,
        Self::SGP_BAD_LENGTH,
        Self::SGP_BAD_ARGUMENT,
        Self::SGP_PANIC,
        Self::SGP_PLATFORM_READ,
        Self::SGP_PLATFORM_SYNTAX,
        Self::SGP_PLATFORM_INVALID,
        Self::SGP_PLATFORM_FORMAT,
        Self::SGP_UNKNOWN_PLATFORM,
        Self::SGP_NO_DAEMON,
        Self::SGP_INCOMPATIBLE,
        Self::SGP_VERSION_MISMATCH,
        Self::SGP_TOO_MANY_CLIENTS,
        Self::SGP_PLATFORM_MISMATCH,
        Self::SGP_PLATFORM_UNKNOWN,
        Self::SGP_DAEMON_GONE,
        Self::SGP_TIMEOUT,
        Self::SGP_TOO_MANY_IN_FLIGHT,
        Self::SGP_NOTHING_IN_FLIGHT,
        Self::SGP_NOT_READY,
        Self::SGP_PROTOCOL_ERROR,
        Self::SGP_IPC_ERROR,
        Self::SGP_WRONG_THREAD,
        Self::SGP_BUFFER_TOO_SMALL,
        Self::SGP_RETIME_NO_LIMITS,
        Self::SGP_RETIME_BAD_LIMIT,
        Self::SGP_RETIME_GRID_TOO_SMALL,
        Self::SGP_RETIME_BAD_PERIOD,
        Self::SGP_PATH_INVALID,
        Self::SGP_RETIME_POSE,
        Self::SGP_RETIME_GEOMETRY,
        Self::SGP_RETIME_INFEASIBLE,
        Self::SGP_RETIME_NOT_VERIFIED,
    ];

    /// The text of [`sgp_result_str`], NUL-terminated.
    fn text(self) -> &'static str {
        match self {
            Self::SGP_OK => "ok\0",
            Self::SGP_NULL_ARGUMENT => "a pointer argument is NULL\0",
            Self::SGP_BAD_LENGTH => {
                "a count is out of range (window of 1..SGP_WINDOW samples, output buffer too short)\0"
            }
            Self::SGP_BAD_ARGUMENT => "an argument has a value the call does not take\0",
            Self::SGP_PANIC => "a panic inside libsgp (a bug), caught at the boundary\0",
            Self::SGP_PLATFORM_READ => "the platform file could not be read\0",
            Self::SGP_PLATFORM_SYNTAX => "the platform TOML has a syntax error or a missing, unknown or mistyped key\0",
            Self::SGP_PLATFORM_INVALID => "the platform TOML's values make no valid platform\0",
            Self::SGP_PLATFORM_FORMAT => "the platform file's format version is not supported\0",
            Self::SGP_UNKNOWN_PLATFORM => "neither a built-in platform nor a readable .toml file\0",
            Self::SGP_NO_DAEMON => "no sgpd serves the service\0",
            Self::SGP_INCOMPATIBLE => "the daemon is incompatible with this client (wire layout, service settings)\0",
            Self::SGP_VERSION_MISMATCH => "the daemon uses another iceoryx2 version\0",
            Self::SGP_TOO_MANY_CLIENTS => "the daemon already serves its maximum number of clients\0",
            Self::SGP_PLATFORM_MISMATCH => "the daemon serves another platform than the one required\0",
            Self::SGP_PLATFORM_UNKNOWN => "the daemon names no platform\0",
            Self::SGP_DAEMON_GONE => "the daemon is gone\0",
            Self::SGP_TIMEOUT => "no answer within the timeout (the daemon is alive)\0",
            Self::SGP_TOO_MANY_IN_FLIGHT => "too many requests in flight\0",
            Self::SGP_NOTHING_IN_FLIGHT => "no such request in flight\0",
            Self::SGP_NOT_READY => "no answer yet\0",
            Self::SGP_PROTOCOL_ERROR => "an answer did not match its request\0",
            Self::SGP_IPC_ERROR => "iceoryx2 failed\0",
            Self::SGP_WRONG_THREAD => "the client belongs to another thread\0",
            Self::SGP_BUFFER_TOO_SMALL => "the output buffer is too small (the count needed is returned)\0",
            Self::SGP_RETIME_NO_LIMITS => "no limit to retime against (give a force limit, a speed limit or both)\0",
            Self::SGP_RETIME_BAD_LIMIT => "a retime limit is not valid (force: finite min < max; speed: finite > 0)\0",
            Self::SGP_RETIME_GRID_TOO_SMALL => "the retime grid needs at least 2 points\0",
            Self::SGP_RETIME_BAD_PERIOD => "the sampling period is not a finite number > 0\0",
            Self::SGP_PATH_INVALID => {
                "the path's rows are not valid (too few, t not increasing, a number not finite)\0"
            }
            Self::SGP_RETIME_POSE => "the path passes a pose that no timing can serve\0",
            Self::SGP_RETIME_GEOMETRY => "the path breaks a geometric limit that no timing changes\0",
            Self::SGP_RETIME_INFEASIBLE => "no timing keeps the forces and speeds within the limits\0",
            Self::SGP_RETIME_NOT_VERIFIED => "the sampled motion still exceeds a limit after the last round\0",
        }
    }
}

/// A short, static, NUL-terminated description of result code `result`
/// ("unknown result code" for a value that is none). Never NULL.
#[no_mangle]
pub extern "C" fn sgp_result_str(result: u32) -> *const c_char {
    let text = sgp_result::all().get(result as usize).map_or("unknown result code\0", |r| r.text());
    text.as_ptr().cast()
}

/// The longest message kept (bytes, without the NUL); longer ones are cut
/// at a character boundary.
pub const SGP_LAST_ERROR_CAPACITY: usize = 1024;

struct LastError {
    len: usize,
    buf: [u8; SGP_LAST_ERROR_CAPACITY],
}

impl fmt::Write for LastError {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = SGP_LAST_ERROR_CAPACITY - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.buf[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

thread_local! {
    static LAST: RefCell<LastError> = const { RefCell::new(LastError { len: 0, buf: [0; SGP_LAST_ERROR_CAPACITY] }) };
    static INJECT_PANIC: Cell<bool> = const { Cell::new(false) };
}

/// Replaces this thread's last error message.
fn set_last(args: fmt::Arguments<'_>) {
    LAST.with(|l| {
        let mut l = l.borrow_mut();
        l.len = 0;
        let _ = l.write_fmt(args);
    });
}

fn clear_last() {
    LAST.with(|l| l.borrow_mut().len = 0);
}

/// Copies the message of the last call on this thread that failed (since
/// the last call that succeeded: every call clears it first) into `buf`,
/// NUL-terminated and cut to `len - 1` bytes. Returns the message's full
/// length in bytes (without the NUL; 0 when there is none), so that a
/// return value >= `len` means it was cut. `buf` may be NULL when `len` is 0.
///
/// # Safety
/// `buf` must be NULL or point to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn sgp_last_error(buf: *mut c_char, len: usize) -> usize {
    LAST.with(|l| {
        let l = l.borrow();
        // Always UTF-8: `write_str` cuts at character boundaries.
        let text = std::str::from_utf8(&l.buf[..l.len]).unwrap_or_default();
        // SAFETY: forwarded from this function's contract.
        unsafe { copy_out(text, buf, len) }
    })
}

/// For tests of the bindings only: while `on`, every entry point called on
/// this thread panics inside its guard (and so returns `SGP_PANIC`),
/// which shows that no panic crosses the boundary. Off by default.
#[no_mangle]
pub extern "C" fn sgp_debug_inject_panic(on: bool) {
    INJECT_PANIC.with(|c| c.set(on));
}

/// A failure: its code; the message is already in this thread's last error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Failure(pub(crate) sgp_result);

/// A failure with code `code` and message `args`.
pub(crate) fn fail(code: sgp_result, args: fmt::Arguments<'_>) -> Failure {
    set_last(args);
    Failure(code)
}

/// The body of an entry point.
pub(crate) type Outcome = Result<(), Failure>;

/// Runs an entry point's body: clears the last error, catches any panic.
pub(crate) fn guard(body: impl FnOnce() -> Outcome) -> sgp_result {
    clear_last();
    let inject = INJECT_PANIC.with(Cell::get);
    let caught = catch_unwind(AssertUnwindSafe(|| {
        if inject {
            panic!("sgp_debug_inject_panic: a panic injected for a test");
        }
        body()
    }));
    match caught {
        Ok(Ok(())) => sgp_result::SGP_OK,
        Ok(Err(Failure(code))) => code,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
                .unwrap_or("(no message)");
            set_last(format_args!("panic inside libsgp: {what}"));
            sgp_result::SGP_PANIC
        }
    }
}

/// The body of the `_free` functions: drops what this library made by
/// `Box::into_raw` (NULL: nothing), catching any panic of its `Drop`.
///
/// # Safety
/// `p` must be NULL or made by `Box::into_raw` in this library, not freed
/// before, and not in use by another thread.
pub(crate) unsafe fn free_boxed<T>(p: *mut T) {
    if p.is_null() {
        return;
    }
    let _ = guard(|| {
        // SAFETY: made by Box::into_raw in this library, freed once (the caller's contract).
        drop(unsafe { Box::from_raw(p) });
        Ok(())
    });
}

/// The body of the constructors: clears `*out` (NULL is refused), so that
/// a failure leaves NULL, then makes the value with `make` and hands it
/// to the caller boxed (its `_free` drops it: [`free_boxed`]); all inside
/// [`guard`].
///
/// # Safety
/// `out` must be NULL or valid for writes of a pointer.
pub(crate) unsafe fn construct<T>(out: *mut *mut T, make: impl FnOnce() -> Result<T, Failure>) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        unsafe { put(out, std::ptr::null_mut(), "out")? };
        let made = make()?;
        // SAFETY: non-NULL (checked above) and writable (the caller's contract).
        unsafe { put(out, Box::into_raw(Box::new(made)), "out") }
    })
}

/// A NULL-pointer failure naming the argument.
pub(crate) fn null(what: &str) -> Failure {
    fail(sgp_result::SGP_NULL_ARGUMENT, format_args!("`{what}` is NULL"))
}

/// `*p` as a shared reference, or `SGP_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `p` must be NULL or valid for reads of a `T` for `'a`.
pub(crate) unsafe fn borrow<'a, T>(p: *const T, what: &str) -> Result<&'a T, Failure> {
    // SAFETY: the caller's contract: NULL or a valid, aligned T.
    unsafe { p.as_ref() }.ok_or_else(|| null(what))
}

/// `*p` as a mutable reference, or `SGP_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `p` must be NULL or valid for reads and writes of a `T` for `'a`, not aliased.
pub(crate) unsafe fn borrow_mut<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    // SAFETY: the caller's contract: NULL or a valid, aligned, unaliased T.
    unsafe { p.as_mut() }.ok_or_else(|| null(what))
}

/// `n` elements at `p` (NULL is refused, whatever `n`).
///
/// # Safety
/// `p` must be NULL or valid for reads of `n` elements for `'a`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], Failure> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL, and the caller gives n readable elements.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// `n` writable elements at `p` (NULL is refused, whatever `n`).
///
/// # Safety
/// `p` must be NULL or valid for reads and writes of `n` elements for `'a`, not aliased.
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Failure> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL, and the caller gives n writable, unaliased elements.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A NUL-terminated UTF-8 string argument.
///
/// # Safety
/// `p` must be NULL or point to a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn c_str<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL and NUL-terminated (the caller's contract).
    let s = unsafe { std::ffi::CStr::from_ptr(p) };
    s.to_str().map_err(|e| fail(sgp_result::SGP_BAD_ARGUMENT, format_args!("`{what}` is not UTF-8: {e}")))
}

/// A NUL-terminated UTF-8 string argument that may be NULL: then `default`.
///
/// # Safety
/// As [`c_str`].
pub(crate) unsafe fn c_str_or<'a>(p: *const c_char, what: &str, default: &'a str) -> Result<&'a str, Failure> {
    match p.is_null() {
        true => Ok(default),
        // SAFETY: the caller's contract.
        false => unsafe { c_str(p, what) },
    }
}

/// Writes `value` to the out-pointer `out`.
///
/// # Safety
/// `out` must be NULL or valid for writes of a `T`.
pub(crate) unsafe fn put<T>(out: *mut T, value: T, what: &str) -> Outcome {
    if out.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL and writable (the caller's contract); `write` does
    // not read or drop what was there (C memory, maybe uninitialized).
    unsafe { out.write(value) };
    Ok(())
}

/// Copies `text` into the caller's buffer as `sgp_last_error` does;
/// returns its full length.
///
/// # Safety
/// `buf` must be NULL or point to `len` writable bytes.
pub(crate) unsafe fn copy_out(text: &str, buf: *mut c_char, len: usize) -> usize {
    if !buf.is_null() && len > 0 {
        let n = text.len().min(len - 1);
        // SAFETY: `len` writable bytes at `buf` (the caller's contract); n + 1 <= len.
        unsafe {
            std::ptr::copy_nonoverlapping(text.as_ptr(), buf.cast::<u8>(), n);
            *buf.add(n) = 0;
        }
    }
    text.len()
}
