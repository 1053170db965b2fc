//! docs/cli.md is the binary's own reference: `sgp --markdown-help` (every
//! command's --help, generated from the parser's definitions) must equal
//! the committed page, so that the page never drifts from the flags.

use std::process::Command;

#[test]
fn docs_cli_md_is_what_the_binary_prints() {
    let out = Command::new(env!("CARGO_BIN_EXE_sgp")).arg("--markdown-help").output().expect("run sgp");
    assert!(out.status.success(), "sgp --markdown-help: {}", String::from_utf8_lossy(&out.stderr));
    let generated = String::from_utf8(out.stdout).expect("UTF-8");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/cli.md");
    let committed = std::fs::read_to_string(path).expect("docs/cli.md");
    if generated != committed {
        let (g, c): (Vec<&str>, Vec<&str>) = (generated.lines().collect(), committed.lines().collect());
        let first = g.iter().zip(&c).position(|(a, b)| a != b).unwrap_or(g.len().min(c.len()));
        panic!(
            "docs/cli.md differs from `sgp --markdown-help` (run scripts/cli-doc.sh); first difference at line {}:\n  binary:    {:?}\n  committed: {:?}",
            first + 1,
            g.get(first).unwrap_or(&"<end>"),
            c.get(first).unwrap_or(&"<end>")
        );
    }
}

#[test]
fn the_reference_covers_every_command_and_the_exit_codes() {
    let out = Command::new(env!("CARGO_BIN_EXE_sgp")).arg("--markdown-help").output().expect("run sgp");
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    for cmd in ["solve", "cue", "fk", "forward", "retime", "simulate", "report", "workspace", "sweep", "bench", "top"] {
        assert!(text.contains(&format!("## `sgp {cmd}`")), "no section for sgp {cmd}");
    }
    assert!(text.contains("Exit codes (sgp and sgpd)"), "the exit-code table is missing");
    assert!(!text.contains("bench-worker"), "the internal bench-worker command is shown");
}
