//! Numeric CSV tables read by column name: the input files of the commands
//! that take more than a trajectory (limb lengths for forward kinematics,
//! states and forces for forward dynamics, force profiles for simulation).
//!
//! A [`ColumnSpec`] names the columns a command needs, in the order it wants
//! them, and optional groups of columns that come all together or not at all
//! (for instance the six limb rates `dot_d1..dot_d6`). Other columns are
//! ignored, so that a richer file (a `*_kin.csv` of the reference data) is
//! valid input. Every error names the file, the physical line (1-based;
//! blank lines and CRLF endings count as they stand in the file) and the
//! column. Fields are plain numbers (no quoting); `nan` and `inf` are read as
//! such, for the solvers to give those rows a status.

use std::io::BufRead;
use std::path::Path;

/// What a command reads from a table.
#[derive(Debug, Clone, Copy)]
pub struct ColumnSpec {
    /// Columns that must be present, in the order the rows give them.
    pub required: &'static [&'static str],
    /// Groups of columns that are present together or not at all; their
    /// values follow the required ones, group by group, in this order.
    pub optional: &'static [&'static [&'static str]],
}

/// A table read by a [`ColumnSpec`].
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Which optional groups the file has, in the spec's order.
    pub groups: Vec<bool>,
    /// The rows: the 1-based physical line, then the values of the required
    /// columns and of the present groups, in the spec's order.
    pub rows: Vec<(u64, Vec<f64>)>,
}

impl Table {
    /// Values per row.
    pub fn width(&self, spec: &ColumnSpec) -> usize {
        spec.required.len()
            + spec.optional.iter().zip(&self.groups).filter(|(_, on)| **on).map(|(g, _)| g.len()).sum::<usize>()
    }
}

/// Why a table could not be read. Every variant names the file; those about
/// a line name it, those about a field name the column.
#[derive(Debug, thiserror::Error)]
pub enum ColumnError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// File path.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{path}:1: empty file: expected a header with the columns {}", .required.join(","))]
    Empty {
        /// File path.
        path: String,
        /// The required columns.
        required: &'static [&'static str],
    },
    /// A required column is not in the header.
    #[error("{path}:1: no column `{column}` (the header needs {})", .required.join(","))]
    MissingColumn {
        /// File path.
        path: String,
        /// The missing column.
        column: &'static str,
        /// Every required column.
        required: &'static [&'static str],
    },
    /// Some but not all columns of an optional group are in the header.
    #[error("{path}:1: column `{present}` is there but `{missing}` is not (give all of {} or none)", .group.join(","))]
    PartialGroup {
        /// File path.
        path: String,
        /// A column of the group that is there.
        present: &'static str,
        /// One that is not.
        missing: &'static str,
        /// The whole group.
        group: &'static [&'static str],
    },
    /// A column name appears twice in the header.
    #[error("{path}:1: column `{column}` appears twice (columns {first} and {second})")]
    DuplicateColumn {
        /// File path.
        path: String,
        /// The column name.
        column: String,
        /// 1-based position of its first appearance.
        first: usize,
        /// 1-based position of its second appearance.
        second: usize,
    },
    /// A row's field count or a field (the one [`RowError`] of sgp's CSV readers).
    #[error(transparent)]
    Row(#[from] RowError),
    /// The text is not valid UTF-8.
    #[error("{path}:{line}: malformed CSV: invalid UTF-8")]
    Malformed {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
    },
    /// The file has a header but no rows.
    #[error("{path}: no rows after the header")]
    NoRows {
        /// File path.
        path: String,
    },
}

/// A row that a CSV reader of sgp's inputs (this module's [`read_columns`],
/// `trajectory::read_trajectory`) cannot read: the same words for both.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RowError {
    /// A row has another number of fields than the header.
    #[error("{path}:{line}: expected {expected} fields (as the header), found {found}")]
    FieldCount {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// Fields in the header.
        expected: usize,
        /// Fields in this row.
        found: usize,
    },
    /// A field that is read is not a number.
    #[error("{path}:{line}: field `{field}` = `{text}` is not a number")]
    NotANumber {
        /// File path.
        path: String,
        /// 1-based line.
        line: u64,
        /// Column name.
        field: &'static str,
        /// The text found (at most 40 characters).
        text: String,
    },
}

/// `text` (a trimmed field of column `field` on 1-based line `line` of
/// the file `path` names) as a number; `nan` and `inf` are numbers.
pub(crate) fn number(
    text: &str,
    path: impl FnOnce() -> String,
    line: u64,
    field: &'static str,
) -> Result<f64, RowError> {
    text.parse::<f64>().map_err(|_| RowError::NotANumber {
        path: path(),
        line,
        field,
        text: text.chars().take(40).collect(),
    })
}

/// The lines of a CSV text with their physical numbers, CRLF endings taken
/// off. The one line reader of sgp's CSV inputs.
#[derive(Debug)]
pub struct CsvLines<R> {
    lines: std::io::Lines<std::io::BufReader<R>>,
    number: u64,
}

/// Why a line could not be read.
#[derive(Debug)]
pub enum LineError {
    /// Line `.0` is not valid UTF-8.
    InvalidUtf8(u64),
    /// The reader failed.
    Io(std::io::Error),
}

impl<R: std::io::Read> CsvLines<R> {
    /// The lines of `reader`.
    pub fn new(reader: R) -> Self {
        Self { lines: std::io::BufReader::new(reader).lines(), number: 0 }
    }

    /// The next line and its 1-based number, or None at the end.
    pub fn next_line(&mut self) -> Result<Option<(u64, String)>, LineError> {
        self.number += 1;
        match self.lines.next() {
            None => Ok(None),
            Some(Ok(mut l)) => {
                if l.ends_with('\r') {
                    l.pop();
                }
                Ok(Some((self.number, l)))
            }
            Some(Err(e)) if e.kind() == std::io::ErrorKind::InvalidData => Err(LineError::InvalidUtf8(self.number)),
            Some(Err(e)) => Err(LineError::Io(e)),
        }
    }
}

/// Reads a table by `spec` from any reader; `origin` names it in errors.
pub fn read_columns<R: std::io::Read>(reader: R, origin: &str, spec: &ColumnSpec) -> Result<Table, ColumnError> {
    let path = || origin.to_string();
    let mut lines = CsvLines::new(reader);
    let mut next = || match lines.next_line() {
        Ok(l) => Ok(l),
        Err(LineError::InvalidUtf8(line)) => Err(ColumnError::Malformed { path: path(), line }),
        Err(LineError::Io(source)) => Err(ColumnError::Read { path: path(), source }),
    };
    let Some((_, header)) = next()? else {
        return Err(ColumnError::Empty { path: path(), required: spec.required });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    for (j, name) in names.iter().enumerate() {
        if let Some(first) = names[..j].iter().position(|n| n == name) {
            return Err(ColumnError::DuplicateColumn {
                path: path(),
                column: name.to_string(),
                first: first + 1,
                second: j + 1,
            });
        }
    }
    let find = |c: &str| names.iter().position(|n| *n == c);
    // (column index in the file, column name) of every value a row gives.
    let mut wanted: Vec<(usize, &'static str)> = Vec::new();
    for &c in spec.required {
        let j = find(c).ok_or(ColumnError::MissingColumn { path: path(), column: c, required: spec.required })?;
        wanted.push((j, c));
    }
    let mut groups = Vec::with_capacity(spec.optional.len());
    for &group in spec.optional {
        let found: Vec<Option<usize>> = group.iter().map(|c| find(c)).collect();
        let present = found.iter().position(Option::is_some);
        let missing = found.iter().position(Option::is_none);
        match (present, missing) {
            (Some(p), Some(m)) => {
                return Err(ColumnError::PartialGroup { path: path(), present: group[p], missing: group[m], group })
            }
            (Some(_), None) => {
                wanted.extend(found.iter().zip(group).map(|(j, c)| (j.unwrap_or_default(), *c)));
                groups.push(true);
            }
            _ => groups.push(false),
        }
    }
    let mut rows = Vec::new();
    while let Some((line, text)) = next()? {
        if text.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(RowError::FieldCount { path: path(), line, expected: names.len(), found: fields.len() }.into());
        }
        let mut values = Vec::with_capacity(wanted.len());
        for &(j, field) in &wanted {
            values.push(number(fields[j], path, line, field)?);
        }
        rows.push((line, values));
    }
    if rows.is_empty() {
        return Err(ColumnError::NoRows { path: path() });
    }
    Ok(Table { groups, rows })
}

/// Reads a table file by `spec`.
pub fn load_columns(path: &Path, spec: &ColumnSpec) -> Result<Table, ColumnError> {
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| ColumnError::Read { path: origin.clone(), source })?;
    read_columns(file, &origin, spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: ColumnSpec = ColumnSpec { required: &["t", "d1", "d2"], optional: &[&["v1", "v2"], &["a1", "a2"]] };

    fn read(text: &str) -> Result<Table, ColumnError> {
        read_columns(text.as_bytes(), "f.csv", &SPEC)
    }

    #[test]
    fn columns_are_found_by_name_in_any_order_and_others_ignored() {
        let t = read("d2,junk,t,v2,d1,v1\n2,x,0.5,4,1,3\n\n5,y,1.5,7,nan,6\n").unwrap();
        assert_eq!(t.groups, [true, false]);
        assert_eq!(t.width(&SPEC), 5);
        assert_eq!(t.rows[0], (2, vec![0.5, 1.0, 2.0, 3.0, 4.0]));
        assert_eq!(t.rows[1].0, 4, "the physical line, the blank line counted");
        assert!(t.rows[1].1[1].is_nan());
        let crlf = read("t,d1,d2\r\n0,1,2\r\n").unwrap();
        assert_eq!(crlf.rows, [(2, vec![0.0, 1.0, 2.0])]);
    }

    #[test]
    fn every_error_names_file_line_and_column() {
        let cases: [(&str, &str); 9] = [
            ("", "f.csv:1: empty file: expected a header with the columns t,d1,d2"),
            ("t,d1\n0,1\n", "f.csv:1: no column `d2` (the header needs t,d1,d2)"),
            ("t,d1,d2,v1\n", "f.csv:1: column `v1` is there but `v2` is not (give all of v1,v2 or none)"),
            ("t,d1,d2,d1\n", "f.csv:1: column `d1` appears twice (columns 2 and 4)"),
            ("t,d1,d2\n0,1,2\n0,1\n", "f.csv:3: expected 3 fields (as the header), found 2"),
            ("t,d1,d2\n0,1,2\n\n0,1m,2\n", "f.csv:4: field `d1` = `1m` is not a number"),
            ("t,d1,d2\n", "f.csv: no rows after the header"),
            ("t,d1,d2\n0,1,\n", "f.csv:2: field `d2` = `` is not a number"),
            ("t,d1,d2,junk\n0,1,2,not read\n", ""),
        ];
        for (text, want) in cases {
            match read(text) {
                Ok(_) => assert_eq!(want, "", "{text:?} was accepted"),
                Err(e) => assert_eq!(e.to_string(), want, "{text:?}"),
            }
        }
        let e = read_columns(&b"t,d1,d2\n0,\xff,2\n"[..], "f.csv", &SPEC).unwrap_err();
        assert!(matches!(e, ColumnError::Malformed { line: 2, .. }), "{e}");
        let e = load_columns(Path::new("/nonexistent/x.csv"), &SPEC).unwrap_err();
        assert!(matches!(e, ColumnError::Read { .. }), "{e}");
    }
}
