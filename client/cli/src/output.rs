//! Where a command's outputs go: the output CSV (a file or stdout, `--out`
//! as [`OutArg`]) and the plot, checked before anything is solved, and the
//! one error type of writing them, with its exit codes (input problems 2,
//! output problems 4, a reader that went away ends the run quietly).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use clap::Args;

use crate::exit::{Failure, BAD_INPUT, OK, RUNTIME};
use sgp_plot::PlotError;

/// Why a command's output CSV or plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The plot file ends neither in `.svg` nor in `.png` (exit 2).
    #[error("{0}: the plot file must end in .svg or .png")]
    PlotFormat(String),
    /// The plot's directory does not exist or takes no new file (exit 4,
    /// found before anything is solved).
    #[error("{path}: cannot write the plot there: the directory {dir} {reason}")]
    PlotDirectory {
        /// The plot file.
        path: String,
        /// Its directory.
        dir: String,
        /// "does not exist", or why it takes no new file.
        reason: String,
    },
    /// The output file (`--out`, or a file in `--out DIR`) cannot be
    /// created (exit 4).
    #[error("--out {path}: cannot create the output file: {source}")]
    Create {
        /// The output file.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Writing the output failed (exit 4; a reader that went away, as in
    /// `sgp solve ... | head`, ends the run quietly with exit 0).
    #[error("writing the output: {0}")]
    Write(std::io::Error),
    /// The plot could not be drawn (exit 4).
    #[error(transparent)]
    Plot(PlotError),
    /// An output directory (`--out DIR`) cannot be created (exit 4).
    #[error("{path}: cannot create the output directory: {source}")]
    Directory {
        /// The directory.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

/// `--out FILE.csv|-` as the commands that write one CSV take it (`sgp
/// solve`, `fk`, `forward`, `simulate`, `retime`), flattened into their
/// arguments; a command whose `--out` says more (`sgp cue`: its columns)
/// or is a directory (`report`, `workspace`, `sweep`) declares its own.
#[derive(Debug, Clone, Args)]
pub struct OutArg {
    /// Output CSV file, or - for stdout.
    #[arg(id = "out", long = "out", default_value = "-", value_name = "FILE.csv|-")]
    pub name: String,
}

/// Where a command writes: its CSV (`None`: stdout) and its plot, if any.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// The output CSV file, `None` for stdout.
    pub out: Option<PathBuf>,
    /// The plot file.
    pub plot: Option<PathBuf>,
}

impl Outputs {
    /// From `--out FILE|-` and `--plot FILE`: the plot's path is checked
    /// now, before anything is solved ([`check_plot_path`]).
    pub fn from_args(out: &str, plot: Option<&Path>) -> Result<Self, OutputError> {
        if let Some(p) = plot {
            check_plot_path(p)?;
        }
        Ok(Self { out: (out != "-").then(|| PathBuf::from(out)), plot: plot.map(Path::to_path_buf) })
    }
}

impl OutputError {
    /// The exit code.
    pub fn code(&self) -> u8 {
        match self {
            OutputError::PlotFormat(_) => BAD_INPUT,
            OutputError::Write(e) if e.kind() == std::io::ErrorKind::BrokenPipe => OK,
            OutputError::PlotDirectory { .. }
            | OutputError::Create { .. }
            | OutputError::Write(_)
            | OutputError::Plot(_)
            | OutputError::Directory { .. } => RUNTIME,
        }
    }
}

impl From<OutputError> for Failure {
    fn from(e: OutputError) -> Self {
        match &e {
            OutputError::Write(io) if io.kind() == std::io::ErrorKind::BrokenPipe => Failure::quiet(OK),
            _ => Failure { code: e.code(), message: e.to_string() },
        }
    }
}

/// Checks a `--plot` path before any solving: its extension (.svg or .png)
/// and that its directory exists and takes a new file.
pub fn check_plot_path(path: &Path) -> Result<(), OutputError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("svg" | "png")) {
        return Err(OutputError::PlotFormat(path.display().to_string()));
    }
    check_writable_dir(path)
}

/// Checks that the directory of the file `path` exists and takes a new file.
pub fn check_writable_dir(path: &Path) -> Result<(), OutputError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let fail = |reason: String| OutputError::PlotDirectory {
        path: path.display().to_string(),
        dir: dir.display().to_string(),
        reason,
    };
    if !dir.is_dir() {
        return Err(fail("does not exist".into()));
    }
    let probe = dir.join(format!(".sgp-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(fail(format!("does not take new files ({e})"))),
    }
}

/// Creates the output directory `dir` (and its parents) if missing, and
/// checks that it takes new files.
pub fn create_out_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir)
        .map_err(|source| OutputError::Directory { path: dir.display().to_string(), source })?;
    check_writable_dir(&dir.join("probe"))
}

/// Why the output file `path` could not be created, naming its directory
/// when that is what is missing.
pub fn create_error(path: &Path, e: std::io::Error) -> OutputError {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let source = if e.kind() == std::io::ErrorKind::NotFound && !dir.is_dir() {
        std::io::Error::new(e.kind(), format!("the directory {} does not exist", dir.display()))
    } else {
        e
    };
    OutputError::Create { path: path.display().to_string(), source }
}

/// The output: the file `path` (created now), or stdout for None.
pub fn open_output(path: Option<&Path>) -> Result<BufWriter<Box<dyn Write>>, OutputError> {
    let out: Box<dyn Write> = match path {
        Some(p) => Box::new(std::fs::File::create(p).map_err(|e| create_error(p, e))?),
        None => Box::new(std::io::stdout().lock()),
    };
    Ok(BufWriter::new(out))
}

/// The rest of a CSV row that has no answer (after its t): `blanks` empty
/// fields, then its status.
pub fn write_failed_row(out: &mut impl Write, blanks: usize, status: &str) -> Result<(), OutputError> {
    for _ in 0..blanks {
        out.write_all(b",").map_err(OutputError::Write)?;
    }
    writeln!(out, ",{status}").map_err(OutputError::Write)
}

/// Ends a command's CSV (flushed and closed, so that the summary follows
/// its last row), then prints the run's title and summary on stderr.
pub fn finish_output(mut out: impl Write, title: &str, summary: &impl std::fmt::Display) -> Result<(), OutputError> {
    out.flush().map_err(OutputError::Write)?;
    drop(out);
    eprintln!("{title}");
    eprint!("{summary}");
    Ok(())
}
