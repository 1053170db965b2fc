//! The caller's arrays: checked (type, dtype, shape, alignment), borrowed
//! through rust-numpy's borrow tracking (inputs read-only, outputs
//! writable: an output that overlaps another argument is refused, not
//! raced), read and written in place through strided views (C order,
//! Fortran order, slices with any strides: nothing is copied as a whole),
//! and a batch split into row ranges for `threads=K`.

use ndarray::{ArrayView, ArrayView2, ArrayViewMut, ArrayViewMut1, ArrayViewMut2, Axis, Dimension};
use numpy::{
    BorrowError, Element, PyArray, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray, PyReadwriteArray,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use sgp_core::window::WINDOW_MAX;

use crate::errors::Error;

/// A batch is split over threads only in parts of at least this many rows
/// (a thread costs about as much to start as a few windows to solve).
pub const MIN_ROWS_PER_THREAD: usize = 4 * WINDOW_MAX;

/// The largest `threads=` accepted.
pub const MAX_THREADS: usize = 1024;

/// A float64 array of any rank the call fixes.
pub type Floats<'py, D> = Bound<'py, PyArray<f64, D>>;
/// An (N, k) float64 array.
pub type Floats2<'py> = Bound<'py, PyArray<f64, ndarray::Ix2>>;
/// An (N,) uint32 array of codes (statuses, bits, classes, counts).
pub type Codes<'py> = Bound<'py, PyArray<u32, ndarray::Ix1>>;

/// `shape` as Python prints it, `N` for a free first dimension.
fn shape_text(shape: &[Option<usize>]) -> String {
    let dims: Vec<String> = shape.iter().map(|d| d.map_or("N".to_string(), |d| d.to_string())).collect();
    match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    }
}

/// `obj` as an array of `T` with `shape` (`None`: any length; the first
/// dimension is the batch), or a `TypeError` (not a numpy array, another
/// dtype) / `ValueError` (another shape, misaligned) naming `name`.
pub fn checked<'py, T: Element, D: Dimension>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    shape: &[Option<usize>],
) -> Result<Bound<'py, PyArray<T, D>>, Error> {
    let py = obj.py();
    let want = T::get_dtype(py);
    // The messages are made only on the error paths: str() of a numpy
    // dtype runs Python code (numpy's _dtype.py), some 30k instructions.
    let what = || {
        let dtype = want.str().map_or("?".into(), |s| s.to_string());
        format!("a numpy array of {dtype} with shape {}", shape_text(shape))
    };
    let Ok(arr) = obj.cast::<PyUntypedArray>() else {
        let ty = obj.get_type().name().map_or("?".into(), |s| s.to_string());
        return Err(Error::ty(format!(
            "`{name}` must be {}, not {ty} (numpy.asarray(..., dtype=...) makes one)",
            what()
        )));
    };
    if !arr.dtype().is_equiv_to(&want) {
        let got = arr.dtype().str().map_or("?".into(), |s| s.to_string());
        return Err(Error::ty(format!("`{name}` must be {}, not an array of {got} (.astype() converts it)", what())));
    }
    let ok =
        arr.ndim() == shape.len() && arr.shape().iter().zip(shape).all(|(got, want)| want.is_none_or(|w| *got == w));
    if !ok {
        let got: Vec<Option<usize>> = arr.shape().iter().map(|&d| Some(d)).collect();
        return Err(Error::value(format!("`{name}` must have shape {}, not {}", shape_text(shape), shape_text(&got))));
    }
    if !arr.is_aligned() {
        return Err(Error::value(format!("`{name}` is not aligned for its dtype (copy it: numpy.array(...))")));
    }
    // The dtype and the number of dimensions were checked just above.
    arr.cast::<PyArray<T, D>>().cloned().map_err(|_| Error::ty(format!("`{name}` must be {}", what())))
}

/// A read-only borrow of `a`.
pub fn read<'py, T: Element, D: Dimension>(
    a: &Bound<'py, PyArray<T, D>>,
    name: &str,
) -> Result<PyReadonlyArray<'py, T, D>, Error> {
    a.try_readonly().map_err(|_| Error::value(format!("`{name}` is being written by another call right now")))
}

/// A writable borrow of output `a`.
pub fn write<'py, T: Element, D: Dimension>(
    a: &Bound<'py, PyArray<T, D>>,
    name: &str,
) -> Result<PyReadwriteArray<'py, T, D>, Error> {
    a.try_readwrite().map_err(|e| match e {
        BorrowError::NotWriteable => Error::value(format!("output `{name}` is read-only")),
        _ => Error::value(format!(
            "output `{name}` shares memory with another argument of this call (or another call uses it right now)"
        )),
    })
}

/// The output arrays given as `out=` (a tuple or list of `names.len()`
/// arrays, in that order), or None.
pub fn out_arrays<'py>(
    out: Option<&Bound<'py, PyAny>>,
    names: &[&str],
) -> Result<Vec<Option<Bound<'py, PyAny>>>, Error> {
    named_arrays(out, "out", names)
}

/// The arrays of argument `arg` (a tuple or list of `names.len()` arrays,
/// in that order), or None.
pub fn named_arrays<'py>(
    out: Option<&Bound<'py, PyAny>>,
    arg: &str,
    names: &[&str],
) -> Result<Vec<Option<Bound<'py, PyAny>>>, Error> {
    let want = || format!("`{arg}` must be a tuple of {} arrays ({})", names.len(), names.join(", "));
    match out {
        None => Ok(vec![None; names.len()]),
        Some(o) if o.is_none() => Ok(vec![None; names.len()]),
        Some(o) => {
            let items: Vec<Bound<'py, PyAny>> = match o.cast::<PyTuple>() {
                Ok(t) => t.iter().collect(),
                Err(_) => o.extract().map_err(|_| Error::ty(want()))?,
            };
            if items.len() != names.len() {
                return Err(Error::value(format!("{}, not {}", want(), items.len())));
            }
            Ok(items.into_iter().map(Some).collect())
        }
    }
}

/// Output `name`: the caller's array (checked as [`checked`]) or a new
/// C-ordered one of `shape`. A new array is not initialized: every batch
/// writes every element of its outputs.
pub fn output<'py, T: Element, D: Dimension>(
    py: Python<'py>,
    given: Option<&Bound<'py, PyAny>>,
    name: &str,
    shape: &[usize],
) -> Result<Bound<'py, PyArray<T, D>>, Error> {
    match given {
        Some(a) => checked(a, name, &shape.iter().map(|&d| Some(d)).collect::<Vec<_>>()),
        None => {
            let dims = D::from_dimension(&ndarray::IxDyn(shape))
                .ok_or_else(|| Error::value(format!("`{name}`: {} dimensions", shape.len())))?;
            // SAFETY: the array is written in full before Python sees it
            // (every kernel writes every element of every output row).
            Ok(unsafe { PyArray::<T, D>::new(py, dims, false) })
        }
    }
}

/// `threads=` checked: 1 to [`MAX_THREADS`].
pub fn threads(k: usize) -> Result<usize, Error> {
    if (1..=MAX_THREADS).contains(&k) {
        Ok(k)
    } else {
        Err(Error::value(format!("`threads` must be 1 to {MAX_THREADS}, not {k}")))
    }
}

/// An (N, 6) input as the kernels read it: a C-ordered array as one slice
/// (a row is one bounds check and six loads), any other layout through
/// its strides.
#[derive(Debug)]
pub enum In<'a> {
    /// Standard layout: row i at `6 i .. 6 i + 6`.
    Flat(&'a [f64]),
    /// Any strides.
    Strided(ArrayView2<'a, f64>),
}

impl<'a> In<'a> {
    /// The fast form of `v` where its layout has one.
    pub fn new(v: ArrayView2<'a, f64>) -> Self {
        match v.to_slice() {
            Some(s) if v.ncols() == 6 => In::Flat(s),
            _ => In::Strided(v),
        }
    }

    /// Row i.
    #[inline]
    pub fn row(&self, i: usize) -> [f64; 6] {
        match self {
            In::Flat(s) => {
                let mut r = [0.0; 6];
                r.copy_from_slice(&s[6 * i..6 * i + 6]);
                r
            }
            In::Strided(v) => std::array::from_fn(|k| v[[i, k]]),
        }
    }
}

/// An (N, k) output as the kernels write it: C-ordered as one slice, any
/// other layout through its strides.
#[derive(Debug)]
pub enum Out<'a> {
    /// Standard layout, k columns.
    Flat(&'a mut [f64], usize),
    /// Any strides.
    Strided(ArrayViewMut2<'a, f64>),
}

impl<'a> Out<'a> {
    /// The fast form of `v` where its layout has one.
    pub fn new(v: ArrayViewMut2<'a, f64>) -> Self {
        let k = v.ncols();
        if v.is_standard_layout() {
            if let Some(s) = v.into_slice() {
                return Out::Flat(s, k);
            }
            unreachable!("a standard-layout view is one slice")
        }
        Out::Strided(v)
    }

    /// Writes `v` (the row's k = N numbers) into row i; N fixed, so that
    /// the copy is N moves, not a call of memcpy.
    #[inline]
    pub fn put<const N: usize>(&mut self, i: usize, v: &[f64; N]) {
        match self {
            Out::Flat(s, k) => {
                let row: &mut [f64; N] = (&mut s[*k * i..*k * i + N]).try_into().expect("a row of N numbers");
                *row = *v;
            }
            Out::Strided(a) => {
                for (k, x) in v.iter().enumerate() {
                    a[[i, k]] = *x;
                }
            }
        }
    }

    /// Fills row i with NaN (a sample without an answer).
    #[inline]
    pub fn nan(&mut self, i: usize) {
        match self {
            Out::Flat(s, k) => s[*k * i..*k * (i + 1)].fill(f64::NAN),
            Out::Strided(a) => a.row_mut(i).fill(f64::NAN),
        }
    }
}

/// Writes `v` at index i of an optional (N,) view.
#[inline]
pub fn put1<T: Copy>(a: &mut Option<ArrayViewMut1<'_, T>>, i: usize, v: T) {
    if let Some(a) = a {
        a[i] = v;
    }
}

/// What a batch's arguments are split into for its threads: views (and
/// tuples and options of views) cut at a row.
pub trait Rows: Sized + Send {
    /// Rows `..at` and `at..`.
    fn split(self, at: usize) -> (Self, Self);
}

impl<A: Sync, D: Dimension> Rows for ArrayView<'_, A, D> {
    fn split(self, at: usize) -> (Self, Self) {
        self.split_at(Axis(0), at)
    }
}

impl<A: Send, D: Dimension> Rows for ArrayViewMut<'_, A, D> {
    fn split(self, at: usize) -> (Self, Self) {
        self.split_at(Axis(0), at)
    }
}

impl<R: Rows> Rows for Option<R> {
    fn split(self, at: usize) -> (Self, Self) {
        match self {
            Some(r) => {
                let (a, b) = r.split(at);
                (Some(a), Some(b))
            }
            None => (None, None),
        }
    }
}

macro_rules! tuple_rows {
    ($($t:ident $v:ident $a:ident $b:ident),+) => {
        impl<$($t: Rows),+> Rows for ($($t,)+) {
            fn split(self, at: usize) -> (Self, Self) {
                let ($($v,)+) = self;
                $(let ($a, $b) = $v.split(at);)+
                (($($a,)+), ($($b,)+))
            }
        }
    };
}

tuple_rows!(A a a0 a1, B b b0 b1);
tuple_rows!(A a a0 a1, B b b0 b1, C c c0 c1);
tuple_rows!(A a a0 a1, B b b0 b1, C c c0 c1, D d d0 d1, E e e0 e1, F f f0 f1);
tuple_rows!(A a a0 a1, B b b0 b1, C c c0 c1, D d d0 d1, E e e0 e1, F f f0 f1, G g g0 g1, H h h0 h1);
tuple_rows!(A a a0 a1, B b b0 b1, C c c0 c1, D d d0 d1, E e e0 e1, F f f0 f1, G g g0 g1, H h h0 h1, I i i0 i1);

/// Runs `kernel` on the `n` rows of `data`, split into up to `threads`
/// parts of whole windows ([`WINDOW_MAX`] rows) and at least
/// [`MIN_ROWS_PER_THREAD`] rows each; the last part runs on the calling
/// thread. The answers do not depend on the split (every sample's answer
/// is its own).
pub fn run<R: Rows>(n: usize, threads: usize, data: R, kernel: impl Fn(R) + Sync) {
    let parts = threads.min(n.div_ceil(MIN_ROWS_PER_THREAD)).max(1);
    if parts == 1 {
        return kernel(data);
    }
    let size = n.div_ceil(parts).next_multiple_of(WINDOW_MAX);
    let kernel = &kernel;
    std::thread::scope(|s| {
        let (mut rest, mut left) = (data, n);
        while left > size {
            let (head, tail) = rest.split(size);
            s.spawn(move || kernel(head));
            (rest, left) = (tail, left - size);
        }
        kernel(rest);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn a_split_batch_sees_every_row_once() {
        for (n, threads) in [(0, 1), (1, 2), (255, 2), (256, 2), (257, 2), (1000, 3), (10_000, 7), (64 * 5, 8)] {
            let a = Array2::from_shape_fn((n, 2), |(i, k)| (2 * i + k) as f64);
            let mut b = Array2::<f64>::zeros((n, 2));
            let parts = std::sync::atomic::AtomicUsize::new(0);
            run(n, threads, (a.view(), b.view_mut()), |(a, b)| {
                parts.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let mut b = Out::new(b);
                for i in 0..a.nrows() {
                    b.put(i, &[a[[i, 0]] + 1.0, a[[i, 1]] + 1.0]);
                }
            });
            assert_eq!(b, a.mapv(|v| v + 1.0), "n {n} threads {threads}");
            let used = parts.into_inner();
            assert!(used <= threads.max(1) && used <= n.div_ceil(MIN_ROWS_PER_THREAD).max(1), "{n} {threads}: {used}");
        }
    }

    #[test]
    fn every_layout_reads_and_writes_the_same_rows() {
        let a = Array2::from_shape_fn((5, 6), |(i, k)| (10 * i + k) as f64);
        let f = a.t().as_standard_layout().t().to_owned();
        let wide =
            Array2::from_shape_fn((10, 12), |(i, k)| if i % 2 == 0 && k % 2 == 0 { a[[i / 2, k / 2]] } else { -1.0 });
        let strided = wide.slice(ndarray::s![..;2, ..;2]);
        assert!(matches!(In::new(a.view()), In::Flat(_)));
        assert!(matches!(In::new(strided), In::Strided(_)));
        for v in [a.view(), f.view(), strided] {
            let r = In::new(v);
            for i in 0..5 {
                assert_eq!(r.row(i), std::array::from_fn(|k| (10 * i + k) as f64));
            }
        }
        let mut c = Array2::<f64>::zeros((5, 6));
        let mut w = Array2::<f64>::zeros((10, 12));
        for out in [Out::new(c.view_mut()), Out::new(w.slice_mut(ndarray::s![..;2, ..;2]))] {
            let mut out = out;
            for i in 0..5 {
                out.put(i, &In::new(a.view()).row(i));
            }
            out.nan(4);
        }
        assert_eq!(c.slice(ndarray::s![..4, ..]), a.slice(ndarray::s![..4, ..]));
        assert!(c.row(4).iter().all(|v| v.is_nan()));
        assert_eq!(w.slice(ndarray::s![..8;2, ..;2]), a.slice(ndarray::s![..4, ..]));
        assert!(w.slice(ndarray::s![1..;2, ..]).iter().all(|&v| v == 0.0));
    }

    #[test]
    fn parts_are_whole_windows() {
        let n = 10 * WINDOW_MAX + 3;
        let a = Array2::<f64>::zeros((n, 1));
        let sizes = std::sync::Mutex::new(Vec::new());
        run(n, 2, a.view(), |a| sizes.lock().unwrap().push(a.nrows()));
        let mut sizes = sizes.into_inner().unwrap();
        sizes.sort();
        assert_eq!(sizes, vec![4 * WINDOW_MAX + 3, 6 * WINDOW_MAX]);
    }
}
