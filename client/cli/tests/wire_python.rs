//! The Python client's wire module (`client/python/sgp/_wire.py`) is the
//! output of `sgp wire --format python`, committed: this test fails when
//! the committed file is stale (after a change of `shared/ipc/src/wire/` or of
//! the generator). Regenerate with
//! `target/release/sgp wire --format python > client/python/sgp/_wire.py`.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_committed_python_wire_module_is_the_generated_one() {
    let out =
        Command::new(env!("CARGO_BIN_EXE_sgp")).args(["wire", "--format", "python"]).output().expect("run sgp wire");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let generated = String::from_utf8(out.stdout).expect("utf-8");
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/sgp/_wire.py");
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if committed != generated {
        let line = committed.lines().zip(generated.lines()).position(|(a, b)| a != b).map_or_else(
            || {
                format!(
                    "the files differ in length ({} vs {} lines)",
                    committed.lines().count(),
                    generated.lines().count()
                )
            },
            |i| format!("first difference at line {}", i + 1),
        );
        panic!(
            "{} is stale ({line}); regenerate it with `cargo run --release -p sgp-cli --bin sgp -- wire --format python > client/python/sgp/_wire.py`",
            path.display()
        );
    }
}
