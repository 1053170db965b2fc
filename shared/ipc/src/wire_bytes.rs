//! The wire structs as bytes, for transports that carry bytes instead of
//! shared-memory slots (the Zenoh bridge, `docs/remote.md`): a request
//! message is its [`RequestHeader`] followed by its samples, a response
//! message its [`ResponseHeader`] followed by its answers, each struct in
//! exactly the layout of `docs/wire.md` (little-endian, no padding: the
//! layout tables in [`crate::wire`] sum to each struct's size, which the
//! tests check).
//!
//! Decoding checks only the sizes (a whole header, then whole samples, 1 to
//! [`WINDOW`] of them); what the numbers mean is the daemon's business, as
//! for a request through shared memory.

use crate::wire::{RequestHeader, ResponseHeader, SampleIn, SampleOut, STRUCTS, WINDOW};

// The network form is the in-memory form: this build's hosts are
// little-endian (x86_64, aarch64), as docs/wire.md says the wire is.
#[cfg(target_endian = "big")]
compile_error!("the sgp wire is little-endian; a big-endian host would need byte swaps here");

/// The four wire structs: plain numbers without padding, so any byte
/// pattern of the right length is a valid value. Sealed to those four.
pub trait WireStruct: Copy + Default + sealed::Sealed {
    /// Its size in bytes (the layout table's).
    const SIZE: usize;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::RequestHeader {}
    impl Sealed for super::SampleIn {}
    impl Sealed for super::ResponseHeader {}
    impl Sealed for super::SampleOut {}
}

impl WireStruct for RequestHeader {
    const SIZE: usize = STRUCTS[0].3;
}
impl WireStruct for SampleIn {
    const SIZE: usize = STRUCTS[1].3;
}
impl WireStruct for ResponseHeader {
    const SIZE: usize = STRUCTS[2].3;
}
impl WireStruct for SampleOut {
    const SIZE: usize = STRUCTS[3].3;
}

// Every struct's size is its table's, and its table has no gap.
const _: () = {
    assert!(std::mem::size_of::<RequestHeader>() == RequestHeader::SIZE);
    assert!(std::mem::size_of::<SampleIn>() == SampleIn::SIZE);
    assert!(std::mem::size_of::<ResponseHeader>() == ResponseHeader::SIZE);
    assert!(std::mem::size_of::<SampleOut>() == SampleOut::SIZE);
    let mut i = 0;
    while i < STRUCTS.len() {
        let fields = STRUCTS[i].2;
        let mut end = 0;
        let mut k = 0;
        while k < fields.len() {
            assert!(fields[k].offset == end);
            end += fields[k].size();
            k += 1;
        }
        assert!(end == STRUCTS[i].3);
        i += 1;
    }
};

/// The bytes of `items`.
pub fn bytes_of<T: WireStruct>(items: &[T]) -> &[u8] {
    // SAFETY: T is one of the four wire structs, whose fields are u32, u64
    // and f64 laid out without padding (checked above), so every byte is
    // initialized; the length is the slice's in bytes.
    unsafe { std::slice::from_raw_parts(items.as_ptr().cast::<u8>(), std::mem::size_of_val(items)) }
}

/// Copies `bytes` (exactly `T::SIZE * out.len()` of them) into `out`.
fn copy_into<T: WireStruct>(bytes: &[u8], out: &mut [T]) {
    debug_assert_eq!(bytes.len(), T::SIZE * out.len());
    // SAFETY: as in `bytes_of`, any bit pattern is a valid T; the
    // destination holds exactly `bytes.len()` bytes.
    unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), out.as_mut_ptr().cast::<u8>(), bytes.len()) }
}

/// Why a message's bytes are not a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Shorter than the header.
    #[error("{len} bytes: shorter than the {header} B header")]
    Short {
        /// The message's length (bytes).
        len: usize,
        /// The header's size (bytes).
        header: usize,
    },
    /// The bytes after the header are not whole samples.
    #[error("{len} bytes: {header} B header + {rest} B, not a whole number of {sample} B samples")]
    Partial {
        /// The message's length (bytes).
        len: usize,
        /// The header's size (bytes).
        header: usize,
        /// Bytes after the header.
        rest: usize,
        /// One sample's size (bytes).
        sample: usize,
    },
    /// No sample, or more than [`WINDOW`].
    #[error("{0} samples: a message carries 1 to {WINDOW}")]
    Count(usize),
}

/// A decoded message: a header and up to [`WINDOW`] samples, held inline
/// (no allocation).
#[derive(Debug, Clone)]
pub struct Frame<H, S> {
    /// The header.
    pub header: H,
    len: usize,
    samples: [S; WINDOW],
}

impl<H: WireStruct, S: WireStruct> Frame<H, S> {
    /// A message of `header` and `samples` (at most [`WINDOW`]; the rest is cut).
    pub fn new(header: H, samples: &[S]) -> Self {
        let mut f = Self { header, len: samples.len().min(WINDOW), samples: [S::default(); WINDOW] };
        f.samples[..f.len].copy_from_slice(&samples[..f.len]);
        f
    }

    /// Reads a message: the header, then 1 to [`WINDOW`] whole samples.
    pub fn decode(bytes: &[u8]) -> Result<Self, FrameError> {
        let len = bytes.len();
        if len < H::SIZE {
            return Err(FrameError::Short { len, header: H::SIZE });
        }
        let rest = len - H::SIZE;
        if !rest.is_multiple_of(S::SIZE) {
            return Err(FrameError::Partial { len, header: H::SIZE, rest, sample: S::SIZE });
        }
        let n = rest / S::SIZE;
        if n == 0 || n > WINDOW {
            return Err(FrameError::Count(n));
        }
        let mut header = [H::default()];
        copy_into(&bytes[..H::SIZE], &mut header);
        let mut f = Self { header: header[0], len: n, samples: [S::default(); WINDOW] };
        copy_into(&bytes[H::SIZE..], &mut f.samples[..n]);
        Ok(f)
    }

    /// Appends the message's bytes to `out`.
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(bytes_of(std::slice::from_ref(&self.header)));
        out.extend_from_slice(bytes_of(self.samples()));
    }

    /// The message's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(H::SIZE + self.len * S::SIZE);
        self.encode_into(&mut out);
        out
    }

    /// The samples.
    pub fn samples(&self) -> &[S] {
        &self.samples[..self.len]
    }

    /// The samples, to change in place.
    pub fn samples_mut(&mut self) -> &mut [S] {
        &mut self.samples[..self.len]
    }

    /// The header and the samples, to change in place together.
    pub fn parts_mut(&mut self) -> (&mut H, &mut [S]) {
        (&mut self.header, &mut self.samples[..self.len])
    }
}

/// A request message.
pub type RequestFrame = Frame<RequestHeader, SampleIn>;
/// A response message.
pub type ResponseFrame = Frame<ResponseHeader, SampleOut>;

/// Appends the bytes of the response `header` + `answers` to `out`
/// (without a [`Frame`]'s copy).
pub fn encode_response(header: &ResponseHeader, answers: &[SampleOut], out: &mut Vec<u8>) {
    out.extend_from_slice(bytes_of(std::slice::from_ref(header)));
    out.extend_from_slice(bytes_of(answers));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::Kind;

    fn request() -> RequestFrame {
        let header = RequestHeader {
            seq: 7,
            tag: 0xabcd,
            kind: Kind::Fk.code(),
            flags: 2,
            guess: [1.5; 6],
            ..Default::default()
        };
        let samples: Vec<SampleIn> =
            (0..3).map(|i| SampleIn { t: i as f64, a: [0.25 * i as f64; 6], b: [-1.0; 6], c: [f64::NAN; 6] }).collect();
        RequestFrame::new(header, &samples)
    }

    #[test]
    fn a_message_round_trips_bit_for_bit() {
        let f = request();
        let bytes = f.encode();
        assert_eq!(bytes.len(), 88 + 3 * 152);
        // Field offsets as docs/wire.md: seq at 16, kind at 32, the first sample's t at 88.
        assert_eq!(u64::from_le_bytes(bytes[16..24].try_into().unwrap()), 7);
        assert_eq!(u32::from_le_bytes(bytes[32..36].try_into().unwrap()), 3);
        assert_eq!(f64::from_le_bytes(bytes[88 + 152..88 + 160].try_into().unwrap()), 1.0);
        let back = RequestFrame::decode(&bytes).unwrap();
        assert_eq!(back.header, f.header);
        assert_eq!(back.samples().len(), 3);
        assert_eq!(bytes_of(back.samples()), bytes_of(f.samples()), "NaN payloads included");
    }

    #[test]
    fn wrong_sizes_are_named() {
        let bytes = request().encode();
        assert_eq!(RequestFrame::decode(&bytes[..10]).unwrap_err(), FrameError::Short { len: 10, header: 88 });
        assert_eq!(
            RequestFrame::decode(&bytes[..bytes.len() - 1]).unwrap_err(),
            FrameError::Partial { len: bytes.len() - 1, header: 88, rest: 3 * 152 - 1, sample: 152 }
        );
        assert_eq!(RequestFrame::decode(&bytes[..88]).unwrap_err(), FrameError::Count(0));
        let big = vec![0u8; 88 + 65 * 152];
        assert_eq!(RequestFrame::decode(&big).unwrap_err(), FrameError::Count(65));
        let full = vec![0u8; 88 + 64 * 152];
        assert_eq!(RequestFrame::decode(&full).unwrap().samples().len(), 64);
    }

    #[test]
    fn a_response_encodes_as_its_frame() {
        let h = ResponseHeader { seq: 9, tag: 1, kind: 1, count: 2, ..Default::default() };
        let a = [SampleOut { status: 3, t: 0.5, ..Default::default() }, SampleOut::default()];
        let mut out = Vec::new();
        encode_response(&h, &a, &mut out);
        assert_eq!(out, ResponseFrame::new(h, &a).encode());
        let back = ResponseFrame::decode(&out).unwrap();
        assert_eq!(back.header, h);
        assert_eq!(back.samples()[0].status, 3);
        assert_eq!(bytes_of(back.samples()), bytes_of(&a));
    }
}
