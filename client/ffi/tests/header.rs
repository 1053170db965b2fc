//! include/sgp.h is what cbindgen generates from this crate now: a change
//! of the API that was not regenerated fails here. `SGP_BLESS=1` writes the
//! fresh header instead (then commit it).

use std::path::Path;

#[test]
fn the_committed_header_is_the_generated_one() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("client/ffi/cbindgen.toml");
    let bindings = cbindgen::Builder::new().with_crate(dir).with_config(config).generate().expect("cbindgen");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let path = dir.join("include/sgp.h");
    if std::env::var_os("SGP_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &fresh).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        eprintln!("wrote {}", path.display());
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    if committed != fresh {
        let (old, new) = (String::from_utf8_lossy(&committed), String::from_utf8_lossy(&fresh));
        let first = old
            .lines()
            .zip(new.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(old.lines().count().min(new.lines().count()));
        panic!(
            "{} is not what cbindgen generates from client/ffi/src (first difference at line {}: committed {:?}, generated {:?}); \
             regenerate it with `SGP_BLESS=1 cargo test -p sgp-ffi --test header` and commit it",
            path.display(),
            first + 1,
            old.lines().nth(first).unwrap_or("<end>"),
            new.lines().nth(first).unwrap_or("<end>"),
        );
    }
}
