//! The wire structs' layout as data: one [`Field`] list per struct, the
//! single description from which the docs test (`docs/wire.md`), the
//! layout test below and the generated Python structs (`sgp/_wire.py`) all
//! read.

use super::*;

/// The element type of a wire field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// Unsigned 32-bit integer.
    U32,
    /// Unsigned 64-bit integer.
    U64,
    /// IEEE 754 binary64.
    F64,
}

impl Scalar {
    /// Size in bytes.
    pub const fn size(self) -> usize {
        match self {
            Scalar::U32 => 4,
            Scalar::U64 | Scalar::F64 => 8,
        }
    }
    /// The Rust name (`u32`, `u64`, `f64`).
    pub const fn name(self) -> &'static str {
        match self {
            Scalar::U32 => "u32",
            Scalar::U64 => "u64",
            Scalar::F64 => "f64",
        }
    }
}

/// One field of a wire struct: the single description from which the docs
/// test, the layout test and the generated Python structs all read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: &'static str,
    /// Byte offset.
    pub offset: usize,
    /// Element type.
    pub scalar: Scalar,
    /// Number of elements (1 for a scalar).
    pub count: usize,
}

impl Field {
    const fn new(name: &'static str, offset: usize, scalar: Scalar, count: usize) -> Self {
        Self { name, offset, scalar, count }
    }
    /// Size in bytes.
    pub const fn size(&self) -> usize {
        self.scalar.size() * self.count
    }
}

/// The layout of [`RequestHeader`] (held to the struct by the tests).
pub const REQUEST_HEADER_FIELDS: [Field; 6] = [
    Field::new("listener_id", 0, Scalar::U64, 2),
    Field::new("seq", 16, Scalar::U64, 1),
    Field::new("tag", 24, Scalar::U64, 1),
    Field::new("kind", 32, Scalar::U32, 1),
    Field::new("flags", 36, Scalar::U32, 1),
    Field::new("guess", 40, Scalar::F64, 6),
];

/// The layout of [`SampleIn`].
pub const REQUEST_FIELDS: [Field; 4] = [
    Field::new("t", 0, Scalar::F64, 1),
    Field::new("a", 8, Scalar::F64, 6),
    Field::new("b", 56, Scalar::F64, 6),
    Field::new("c", 104, Scalar::F64, 6),
];

/// The layout of [`ResponseHeader`].
pub const RESPONSE_HEADER_FIELDS: [Field; 8] = [
    Field::new("seq", 0, Scalar::U64, 1),
    Field::new("tag", 8, Scalar::U64, 1),
    Field::new("kind", 16, Scalar::U32, 1),
    Field::new("status", 20, Scalar::U32, 1),
    Field::new("detail_index", 24, Scalar::U32, 1),
    Field::new("count", 28, Scalar::U32, 1),
    Field::new("service_ns", 32, Scalar::U64, 1),
    Field::new("reserved", 40, Scalar::U64, 1),
];

/// The layout of [`SampleOut`].
pub const RESPONSE_FIELDS: [Field; 12] = [
    Field::new("status", 0, Scalar::U32, 1),
    Field::new("detail_index", 4, Scalar::U32, 1),
    Field::new("t", 8, Scalar::F64, 1),
    Field::new("a", 16, Scalar::F64, 6),
    Field::new("b", 64, Scalar::F64, 6),
    Field::new("c", 112, Scalar::F64, 6),
    Field::new("lambda", 160, Scalar::F64, 18),
    Field::new("condition", 304, Scalar::F64, 1),
    Field::new("detail_value", 312, Scalar::F64, 1),
    Field::new("extra", 320, Scalar::F64, 1),
    Field::new("iterations", 328, Scalar::U32, 1),
    Field::new("warnings", 332, Scalar::U32, 1),
];

/// Every wire struct: (Rust and Python name, iceoryx2 type name, fields,
/// size in bytes).
pub const STRUCTS: [(&str, &str, &[Field], usize); 4] = [
    ("RequestHeader", REQUEST_HEADER_TYPE_NAME, &REQUEST_HEADER_FIELDS, 88),
    ("SampleIn", REQUEST_TYPE_NAME, &REQUEST_FIELDS, 152),
    ("ResponseHeader", RESPONSE_HEADER_TYPE_NAME, &RESPONSE_HEADER_FIELDS, 48),
    ("SampleOut", RESPONSE_TYPE_NAME, &RESPONSE_FIELDS, 336),
];

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn the_layout_tables_are_the_structs() {
        let offsets: [&[usize]; 4] = [
            &[
                offset_of!(RequestHeader, listener_id),
                offset_of!(RequestHeader, seq),
                offset_of!(RequestHeader, tag),
                offset_of!(RequestHeader, kind),
                offset_of!(RequestHeader, flags),
                offset_of!(RequestHeader, guess),
            ],
            &[offset_of!(SampleIn, t), offset_of!(SampleIn, a), offset_of!(SampleIn, b), offset_of!(SampleIn, c)],
            &[
                offset_of!(ResponseHeader, seq),
                offset_of!(ResponseHeader, tag),
                offset_of!(ResponseHeader, kind),
                offset_of!(ResponseHeader, status),
                offset_of!(ResponseHeader, detail_index),
                offset_of!(ResponseHeader, count),
                offset_of!(ResponseHeader, service_ns),
                offset_of!(ResponseHeader, reserved),
            ],
            &[
                offset_of!(SampleOut, status),
                offset_of!(SampleOut, detail_index),
                offset_of!(SampleOut, t),
                offset_of!(SampleOut, a),
                offset_of!(SampleOut, b),
                offset_of!(SampleOut, c),
                offset_of!(SampleOut, lambda),
                offset_of!(SampleOut, condition),
                offset_of!(SampleOut, detail_value),
                offset_of!(SampleOut, extra),
                offset_of!(SampleOut, iterations),
                offset_of!(SampleOut, warnings),
            ],
        ];
        let sizes = [
            (size_of::<RequestHeader>(), align_of::<RequestHeader>(), unsafe {
                <RequestHeader as ZeroCopySend>::type_name()
            }),
            (size_of::<SampleIn>(), align_of::<SampleIn>(), unsafe { <SampleIn as ZeroCopySend>::type_name() }),
            (size_of::<ResponseHeader>(), align_of::<ResponseHeader>(), unsafe {
                <ResponseHeader as ZeroCopySend>::type_name()
            }),
            (size_of::<SampleOut>(), align_of::<SampleOut>(), unsafe { <SampleOut as ZeroCopySend>::type_name() }),
        ];
        for (((name, type_name, fields, size), offsets), (got_size, align, got_name)) in
            STRUCTS.iter().zip(offsets).zip(sizes)
        {
            assert_eq!(fields.len(), offsets.len(), "{name}: a field is missing from the table");
            for (f, got) in fields.iter().zip(offsets) {
                assert_eq!(*got, f.offset, "{name}.{}", f.name);
            }
            assert_eq!((got_size, align), (*size, 8), "{name}");
            assert_eq!(got_name, *type_name, "{name}");
            assert!(type_name.ends_with(&format!(".v{WIRE_VERSION}")), "{type_name}");
            // The fields tile the struct.
            let mut end = 0;
            for f in fields.iter() {
                assert_eq!(f.offset, end, "{name}.{} does not follow the previous field", f.name);
                end = f.offset + f.size();
            }
            assert_eq!(end, *size, "{name}");
        }
        let id = 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210u128;
        assert_eq!(RequestHeader::for_listener(id).listener(), id);
        assert_eq!(RequestHeader::for_listener(id).listener_id[0], 0xfedc_ba98_7654_3210);
    }

    #[test]
    fn docs_wire_md_lists_the_same_layout() {
        let doc = include_str!("../../../../docs/wire.md");
        for (name, type_name, fields, _) in STRUCTS {
            for f in fields {
                let row = format!("| {} | {} | `{}` |", f.offset, f.size(), f.name);
                assert!(doc.contains(&row), "docs/wire.md lacks the {name} row `{row}`");
            }
            assert!(doc.contains(type_name), "docs/wire.md lacks {type_name}");
        }
        assert!(doc.contains(DEFAULT_SERVICE), "docs/wire.md lacks {DEFAULT_SERVICE}");
        for s in Status::ALL {
            let row = format!("| {} | `{}` |", s.code(), s.name());
            assert!(doc.contains(&row), "docs/wire.md lacks the status row `{row}`");
        }
        for k in Kind::ALL {
            let row = format!("| {} | `{}` |", k.code(), k.name());
            assert!(doc.contains(&row), "docs/wire.md lacks the kind row `{row}`");
        }
    }

    #[test]
    fn bad_headers_are_refused() {
        let ok = RequestHeader { kind: Kind::Fk.code(), flags: flags::FK_COLD, ..Default::default() };
        assert_eq!(header_problem(&ok, 1), None);
        assert_eq!(header_problem(&ok, WINDOW), None);
        assert_eq!(header_problem(&ok, 0), Some(0));
        assert_eq!(header_problem(&ok, WINDOW + 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { kind: 0, ..ok }, 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { kind: 5, ..ok }, 1), Some(0));
        assert_eq!(header_problem(&RequestHeader { flags: 1 << 7 | flags::SKIP_LAMBDA, ..ok }, 1), Some(1 << 7));
        let both = flags::FK_GUESS | flags::FK_COLD;
        assert_eq!(header_problem(&RequestHeader { flags: both, ..ok }, 1), Some(both));
        assert_eq!(SampleOut::bad_request(2.0, 1 << 7).detail_index, 1 << 7);
        for k in Kind::ALL {
            assert_eq!(Kind::from_code(k.code()), Some(k));
        }
    }
}
