//! `sgp_model`: a validated platform (`sgp_core::Platform`), from a TOML
//! file, a TOML string, or a built-in preset. Immutable once made: one
//! model may be shared by any number of threads (it is `Sync`).

use std::ffi::c_char;

use sgp_core::platform_file::{load_platform, load_platform_file, parse_platform, preset, PlatformError, PRESETS};
use sgp_core::Platform;

use crate::error::{
    borrow, c_str, c_str_or, construct, copy_out, fail, free_boxed, guard, put, sgp_result, slice_mut, Failure,
};
use crate::types::SGP_HASH_LEN;

/// A validated platform model. Opaque; made by `sgp_model_from_file`,
/// `sgp_model_from_toml`, `sgp_model_preset` or `sgp_model_load`, freed by
/// `sgp_model_free`. Thread-safe: it never changes, any number of threads
/// may use one model at once (to make workspaces, to compare hashes).
#[allow(non_camel_case_types)]
#[derive(Debug)]
pub struct sgp_model {
    pub(crate) platform: Platform,
}

/// The result code of a platform error, its message in the last error.
pub(crate) fn platform_failure(e: &PlatformError) -> Failure {
    let code = match e {
        PlatformError::Read { .. } => sgp_result::SGP_PLATFORM_READ,
        PlatformError::Syntax { .. } => sgp_result::SGP_PLATFORM_SYNTAX,
        PlatformError::Invalid { .. } => sgp_result::SGP_PLATFORM_INVALID,
        PlatformError::UnsupportedFormat { .. } => sgp_result::SGP_PLATFORM_FORMAT,
        PlatformError::UnknownPreset { .. } => sgp_result::SGP_UNKNOWN_PLATFORM,
    };
    fail(code, format_args!("{e}"))
}

/// A loaded platform as a new model, or the failure of its load.
fn model_of(loaded: Result<Platform, PlatformError>) -> Result<sgp_model, Failure> {
    Ok(sgp_model { platform: loaded.map_err(|e| platform_failure(&e))? })
}

/// Reads and validates the platform TOML file at `path`; `*out` is the
/// new model (NULL on failure). A bad file gives `SGP_PLATFORM_READ`,
/// `SGP_PLATFORM_SYNTAX`, `SGP_PLATFORM_INVALID` or `SGP_PLATFORM_FORMAT`,
/// and `sgp_last_error` names the file, the line and the key.
///
/// # Safety
/// `path`: NULL or a NUL-terminated string; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_from_file(path: *const c_char, out: *mut *mut sgp_model) -> sgp_result {
    // SAFETY: the caller's contract (`path` NULL or NUL-terminated, `out` NULL or writable).
    unsafe { construct(out, || model_of(load_platform_file(std::path::Path::new(c_str(path, "path")?)))) }
}

/// Parses and validates a platform from TOML text `toml`; `origin` (may be
/// NULL: "<string>") names it in messages. `*out` is the new model (NULL
/// on failure); errors as `sgp_model_from_file`.
///
/// # Safety
/// `toml` and `origin`: NULL or NUL-terminated strings; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_from_toml(
    toml: *const c_char,
    origin: *const c_char,
    out: *mut *mut sgp_model,
) -> sgp_result {
    // SAFETY: the caller's contract (`toml`, `origin` NULL or NUL-terminated, `out` NULL or writable).
    unsafe {
        construct(out, || model_of(parse_platform(c_str(toml, "toml")?, c_str_or(origin, "origin", "<string>")?)))
    }
}

/// The built-in platform `name` (`tsai2000`, the paper's); `*out` is the
/// new model, NULL and `SGP_UNKNOWN_PLATFORM` for another name.
///
/// # Safety
/// `name`: NULL or a NUL-terminated string; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_preset(name: *const c_char, out: *mut *mut sgp_model) -> sgp_result {
    // SAFETY: the caller's contract (`name` NULL or NUL-terminated, `out` NULL or writable).
    unsafe {
        construct(out, || {
            let name = c_str(name, "name")?;
            model_of(preset(name).ok_or_else(|| PlatformError::UnknownPreset {
                name: name.to_string(),
                known: PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            }))
        })
    }
}

/// A platform as the command line's `--platform` takes it: a built-in name,
/// or a path to a TOML file. `*out` is the new model (NULL on failure).
///
/// # Safety
/// `arg`: NULL or a NUL-terminated string; `out`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_load(arg: *const c_char, out: *mut *mut sgp_model) -> sgp_result {
    // SAFETY: the caller's contract (`arg` NULL or NUL-terminated, `out` NULL or writable).
    unsafe { construct(out, || model_of(load_platform(c_str(arg, "arg")?))) }
}

/// Frees a model (NULL: nothing). Workspaces made from it stay valid (each
/// holds its own copy).
///
/// # Safety
/// `model` must be NULL or a model from this library, not freed before, and
/// not in use by another thread.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_free(model: *mut sgp_model) {
    // SAFETY: forwarded from the caller's contract.
    unsafe { free_boxed(model) }
}

/// The model's name, copied into `buf` (NUL-terminated, cut to `len - 1`
/// bytes; `buf` may be NULL when `len` is 0); `*name_len` (may be NULL)
/// gets its full length.
///
/// # Safety
/// `model`: NULL or a live model; `buf`: NULL or `len` writable bytes;
/// `name_len`: NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_name(
    model: *const sgp_model,
    buf: *mut c_char,
    len: usize,
    name_len: *mut usize,
) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let model = unsafe { borrow(model, "model")? };
        // SAFETY: the caller's contract.
        let n = unsafe { copy_out(model.platform.name(), buf, len) };
        if !name_len.is_null() {
            // SAFETY: non-NULL and writable (the caller's contract).
            unsafe { put(name_len, n, "name_len")? };
        }
        Ok(())
    })
}

/// The model's content hash (SHA-256 of its canonical form, the one the
/// daemon announces): `SGP_HASH_LEN` bytes into `hash`. Give it to
/// `sgp_client_options.platform_hash` to connect only to a daemon that
/// serves this platform.
///
/// # Safety
/// `model`: NULL or a live model; `hash`: NULL or `SGP_HASH_LEN` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn sgp_model_hash(model: *const sgp_model, hash: *mut u8) -> sgp_result {
    guard(|| {
        // SAFETY: the caller's contract.
        let model = unsafe { borrow(model, "model")? };
        // SAFETY: the caller's contract: SGP_HASH_LEN writable bytes.
        let out = unsafe { slice_mut(hash, SGP_HASH_LEN, "hash")? };
        out.copy_from_slice(model.platform.content_hash().as_bytes());
        Ok(())
    })
}
