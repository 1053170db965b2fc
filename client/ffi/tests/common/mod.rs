//! What the tests of the C API share: safe wrappers over the entry points
//! (called as Rust functions, the same symbols C links), the offline
//! answers (the daemon's own handler, `sgp_ipc::handler::Physics`, in this
//! process) and bit-for-bit comparison.
#![allow(dead_code)]

use std::ffi::{c_char, CString};
use std::ptr;

use sgp::{
    sgp_last_error, sgp_model, sgp_model_free, sgp_model_preset, sgp_request, sgp_result, sgp_sample_in,
    sgp_sample_out, sgp_workspace, sgp_workspace_free, sgp_workspace_new, sgp_workspace_solve,
};
use sgp_core::Case;
use sgp_ipc::handler::{handle_into, Physics};
use sgp_ipc::wire::{Kind, RequestHeader, SampleIn, SampleOut};

/// This thread's last error message.
pub fn last_error() -> String {
    // SAFETY: NULL with length 0 is allowed.
    let n = unsafe { sgp_last_error(ptr::null_mut(), 0) };
    let mut buf = vec![0u8; n + 1];
    // SAFETY: n + 1 writable bytes.
    unsafe { sgp_last_error(buf.as_mut_ptr().cast::<c_char>(), buf.len()) };
    buf.truncate(n);
    String::from_utf8(buf).expect("UTF-8 message")
}

/// A NUL-terminated copy of `s`.
pub fn c(s: &str) -> CString {
    CString::new(s).expect("no NUL")
}

/// A model handle, freed on drop.
#[derive(Debug)]
pub struct Model(pub *mut sgp_model);

impl Model {
    /// The built-in platform.
    pub fn tsai() -> Self {
        let mut m = ptr::null_mut();
        let name = c("tsai2000");
        // SAFETY: valid string and out-pointer.
        assert_eq!(unsafe { sgp_model_preset(name.as_ptr(), &mut m) }, sgp_result::SGP_OK, "{}", last_error());
        Model(m)
    }
}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { sgp_model_free(self.0) };
    }
}

/// A workspace handle, freed on drop.
#[derive(Debug)]
pub struct Ws(pub *mut sgp_workspace);

impl Ws {
    pub fn new(model: &Model) -> Self {
        let mut w = ptr::null_mut();
        // SAFETY: a live model and a valid out-pointer.
        assert_eq!(unsafe { sgp_workspace_new(model.0, &mut w) }, sgp_result::SGP_OK, "{}", last_error());
        Ws(w)
    }

    /// Solves `samples` as one request into `out`; the result code.
    pub fn solve_into(&self, req: &sgp_request, samples: &[sgp_sample_in], out: &mut [sgp_sample_out]) -> sgp_result {
        // SAFETY: live workspace, valid slices and request.
        unsafe {
            sgp_workspace_solve(
                self.0,
                req,
                samples.as_ptr(),
                samples.len(),
                out.as_mut_ptr(),
                out.len(),
                ptr::null_mut(),
            )
        }
    }

    /// Solves `samples` as one request; panics on a result other than OK.
    pub fn solve(&self, req: &sgp_request, samples: &[sgp_sample_in]) -> Vec<sgp_sample_out> {
        let mut out = vec![sgp_sample_out::default(); samples.len()];
        let r = self.solve_into(req, samples, &mut out);
        assert_eq!(r, sgp_result::SGP_OK, "{}", last_error());
        out
    }
}

impl Drop for Ws {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { sgp_workspace_free(self.0) };
    }
}

/// A request of `kind` with `flags`.
pub fn request(kind: Kind, flags: u32) -> sgp_request {
    sgp_request { kind: kind.code(), flags, guess: [0.0; 6] }
}

/// The request samples of `kind` for case `case` at t = k * dt, k < n (what
/// `sgp_case_requests` gives, computed here by the Rust API).
pub fn case_inputs(case: u8, kind: Kind, dt: f64, n: usize) -> Vec<SampleIn> {
    let model = sgp_core::platform_file::preset("tsai2000").expect("preset");
    let traj = Case::new(case).expect("case").trajectory();
    let samples: Vec<_> = (0..n).map(|k| traj.sample(k as f64 * dt)).collect();
    sgp_client::requests::request_inputs(kind, &model, &samples)
}

/// The daemon's answers to `inputs` sent in requests of `window` samples
/// with header `header` (its flags on every request), computed offline by
/// the daemon's own handler.
pub fn offline(kind: Kind, flags: u32, inputs: &[SampleIn], window: usize) -> Vec<SampleOut> {
    let model = sgp_core::platform_file::preset("tsai2000").expect("preset");
    let mut physics = Physics::new(model, 1);
    let header = RequestHeader { kind: kind.code(), flags, ..RequestHeader::default() };
    let mut all = Vec::with_capacity(inputs.len());
    for chunk in inputs.chunks(window) {
        let mut out = vec![SampleOut::default(); chunk.len()];
        handle_into(&mut physics, 1, &header, chunk, &mut out);
        all.extend(out);
    }
    all
}

/// Every number of an answer as bits (NaN payloads included).
pub fn bits(o: &sgp_sample_out) -> Vec<u64> {
    let mut v = vec![o.status as u64, o.detail_index as u64, o.iterations as u64, o.warnings as u64, o.t.to_bits()];
    for x in o.a.iter().chain(&o.b).chain(&o.c).chain(&o.lambda) {
        v.push(x.to_bits());
    }
    v.extend([o.condition.to_bits(), o.detail_value.to_bits(), o.extra.to_bits()]);
    v
}

/// Asserts that `got` are `want`, bit for bit.
pub fn assert_same(got: &[sgp_sample_out], want: &[SampleOut], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: answer count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(bits(g), bits(w), "{what}: answer {k} differs");
    }
}
