//! The C and C++ programs, compiled with the system's gcc and g++ against
//! the library cargo built for this test (target/<profile>/libsgp.a and
//! libsgp.so): the C motion controller (static) and the C++ one (through
//! sgp.hpp, shared) play reference cases against a real sgpd and
//! in-process, and every answer they print is the Rust offline answer bit
//! for bit; the in-process path and the malformed-input program run under
//! valgrind without a leak or an invalid access; a SIGKILLed daemon is
//! reported by the C program within its timeout; the C++ retime program
//! (tests/c/retime.cpp, through sgp.hpp) gives sgp_core::retime's timing
//! bit for bit and its failures their codes, also under valgrind; the C++
//! cue program (tests/c/cue.cpp) cues a lane change through the daemon and
//! in-process as sgp_core's cueing does, bit for bit, also under valgrind.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::{assert_same, case_inputs, offline};
use sgp::sgp_sample_out;
use sgp_ipc::wire::Kind;
use sgp_tests::{exclusive, output_within, scratch_dir, serial, Scope};

/// The repository root.
fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The libraries cargo built for this test: (libsgp.a, libsgp.so), the
/// newest of target/<profile>/ (a `cargo build`) and target/<profile>/deps/
/// (where `cargo test` leaves them when it builds them only as this test's
/// dependency).
fn libs() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().expect("test executable");
    let deps = exe.parent().expect("target/<profile>/deps").to_path_buf();
    let profile = deps.parent().expect("target/<profile>").to_path_buf();
    let newest = |ext: &str| {
        let mut found: Vec<PathBuf> = vec![profile.join(format!("libsgp.{ext}"))];
        if let Ok(entries) = std::fs::read_dir(&deps) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if (name == format!("libsgp.{ext}") || name.starts_with("libsgp-"))
                    && name.ends_with(&format!(".{ext}"))
                {
                    found.push(e.path());
                }
            }
        }
        let modified = |p: &PathBuf| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        found.into_iter().filter(|p| p.is_file()).max_by_key(modified).unwrap_or_else(|| {
            panic!(
                "no libsgp.{ext} in {} or {}: build the C library first (`cargo build -p sgp-ffi`; scripts/test.sh does)",
                profile.display(),
                deps.display()
            )
        })
    };
    (newest("a"), newest("so"))
}

/// What the Rust standard library needs when libsgp.a is linked statically
/// (`rustc --print native-static-libs`).
pub const NATIVE_LIBS: [&str; 6] = ["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl"];

fn run_compiler(mut cmd: Command, what: &str) {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run the compiler for {what}: {e} (is gcc installed?)"));
    assert!(
        out.status.success(),
        "{what} does not compile ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The compiled programs (once per test process).
struct Programs {
    c: PathBuf,
    cpp: PathBuf,
    malformed: PathBuf,
    retime: PathBuf,
    cue: PathBuf,
}

fn programs() -> &'static Programs {
    static P: OnceLock<Programs> = OnceLock::new();
    P.get_or_init(|| {
        let (static_lib, shared_lib) = libs();
        let dir = scratch_dir("ffi-c", "bin");
        let include = repo().join("client/ffi/include");
        let c_program = |source: &str, out: &str| {
            let exe = dir.join(out);
            let mut cmd = Command::new("cc");
            cmd.args(["-std=c11", "-O2", "-g", "-Wall", "-Wextra", "-Werror", "-I"]).arg(&include);
            cmd.arg(repo().join(source)).arg(&static_lib).args(NATIVE_LIBS).arg("-o").arg(&exe);
            run_compiler(cmd, source);
            exe
        };
        let c = c_program("examples/c/motion_controller.c", "motion_controller_c");
        let malformed = c_program("client/ffi/tests/c/malformed.c", "malformed");
        let cpp_program = |source: &str, out: &str| {
            let exe = dir.join(out);
            let mut cmd = Command::new("c++");
            cmd.args(["-std=c++17", "-O2", "-g", "-Wall", "-Wextra", "-Werror", "-I"]).arg(&include);
            // The shared library by its path (it has no soname: the program records the path).
            cmd.arg(repo().join(source)).arg(&shared_lib).arg("-o").arg(&exe);
            run_compiler(cmd, source);
            exe
        };
        let cpp = cpp_program("examples/cpp/motion_controller.cpp", "motion_controller_cpp");
        let retime = cpp_program("client/ffi/tests/c/retime.cpp", "retime_cpp");
        let cue = cpp_program("client/ffi/tests/c/cue.cpp", "cue_cpp");
        Programs { c, cpp, malformed, retime, cue }
    })
}

/// The answers a program dumped (`--dump`), and the dt and window it used.
fn read_dump(path: &Path) -> (Vec<sgp_sample_out>, f64, usize) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("a header line").split_whitespace().collect();
    let field = |name: &str| head[head.iter().position(|w| *w == name).expect(name) + 1];
    let window: usize = field("window").parse().unwrap();
    let dt = f64::from_bits(u64::from_str_radix(field("dt"), 16).unwrap());
    let mut answers = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w.len(), 5 + 1 + 18 + 18 + 3, "{line}");
        let int = |k: usize| w[k].parse::<u32>().unwrap();
        let f: Vec<f64> = w[5..].iter().map(|h| f64::from_bits(u64::from_str_radix(h, 16).unwrap())).collect();
        let six = |k: usize| <[f64; 6]>::try_from(&f[k..k + 6]).unwrap();
        answers.push(sgp_sample_out {
            status: int(2),
            detail_index: int(3),
            iterations: int(4),
            t: f[0],
            a: six(1),
            b: six(7),
            c: six(13),
            lambda: <[f64; 18]>::try_from(&f[19..37]).unwrap(),
            condition: f[37],
            detail_value: f[38],
            extra: f[39],
            warnings: 0,
        });
    }
    (answers, dt, window)
}

/// Runs `program args` in `scope` (its iceoryx2 root), to completion.
fn run(scope: &Scope, program: &Path, args: &[&str], limit: Duration) -> Output {
    let mut cmd = scope.command(program);
    cmd.args(args);
    output_within(cmd, &program.display().to_string(), limit)
}

/// Checks a run: exit 0, and every dumped answer the offline one.
fn check_run(out: &Output, dump: &Path, case: u8, kind: Kind, what: &str) {
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{what}: {}\n{text}", out.status);
    assert!(text.contains("late cycles") && text.contains("round trip (us): p50"), "{what}: {text}");
    assert!(text.contains("lost 0, wrong 0"), "{what}: {text}");
    let (got, dt, window) = read_dump(dump);
    let want = offline(kind, 0, &case_inputs(case, kind, dt, got.len()), window);
    assert_same(&got, &want, what);
    assert!(got.iter().all(|o| o.status == 0), "{what}: a sample not ok");
}

#[test]
fn the_c_and_cpp_controllers_answer_as_the_rust_offline_solve() {
    let p = programs();
    let scope = Scope::new("ffi-c-daemon").serial(240);
    let _daemon = scope.daemon(&[]);
    let dir = scratch_dir("ffi-c", "dumps");
    for (program, name, case, kind, window) in [
        (&p.c, "C", 1u8, Kind::Inverse, "1"),
        (&p.c, "C", 3, Kind::Forward, "8"),
        (&p.c, "C", 4, Kind::Fk, "1"),
        (&p.c, "C", 7, Kind::Inverse, "64"),
        (&p.cpp, "C++", 1, Kind::Inverse, "1"),
        (&p.cpp, "C++", 6, Kind::Fk, "1"),
    ] {
        for local in [false, true] {
            let what = format!("{name} case {case} {kind:?} x {window}{}", if local { " --local" } else { "" });
            let dump = dir.join(format!("{name}-{case}-{}-{window}-{local}.txt", kind.name()));
            let case_arg = case.to_string();
            let mut args = vec!["--service", &scope.service, "--case", &case_arg, "--kind", kind.name()];
            args.extend(["--cycles", "300", "--rate", "1000", "--dump", dump.to_str().unwrap()]);
            if name == "C" {
                args.extend(["--window", window]);
            }
            if local {
                args.push("--local");
            }
            let out = run(&scope, program, &args, Duration::from_secs(60));
            check_run(&out, &dump, case, kind, &what);
        }
    }
}

#[test]
fn the_in_process_path_runs_clean_under_valgrind() {
    let p = programs();
    let _serial = serial("ffi-valgrind", 600);
    let valgrind = Path::new("/usr/bin/valgrind");
    let valgrind = if valgrind.is_file() { valgrind.to_path_buf() } else { PathBuf::from("valgrind") };
    let version = Command::new(&valgrind).arg("--version").output();
    assert!(
        version.as_ref().is_ok_and(|o| o.status.success()),
        "valgrind is missing ({version:?}): install it (`apt-get install valgrind`; .ci/run does)"
    );
    let scope = Scope::new("ffi-valgrind");
    let dir = scratch_dir("ffi-c", "valgrind");
    let dump = dir.join("local.txt");
    let dump_arg = dump.to_str().unwrap();
    let flags = ["--leak-check=full", "--error-exitcode=1"];
    let retime_dump = dir.join("retime.txt");
    let retime_arg = retime_dump.to_str().unwrap();
    let cue_dump = dir.join("cue.txt");
    let cue_arg = cue_dump.to_str().unwrap();
    let cue_platform = cue_platform();
    let runs: [(&Path, Vec<&str>); 4] = [
        (&p.cue, vec!["--platform", &cue_platform, "--local", "--n", "60", "--dump", cue_arg]),
        (&p.c, vec!["--local", "--case", "3", "--kind", "fk", "--window", "4", "--cycles", "40", "--dump", dump_arg]),
        (&p.malformed, vec![]),
        // A small grid and a coarse output: the C++ wrapper's paths, not the solver's speed, are what is checked.
        (&p.retime, vec!["--case", "1", "--grid", "200", "--dt", "0.01", "--dump", retime_arg]),
    ];
    for (program, args) in runs {
        let mut cmd = scope.command(&valgrind);
        cmd.args(flags).arg(program).args(&args);
        let started = Instant::now();
        let out = output_within(cmd, "valgrind", Duration::from_secs(300));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("Memcheck"), "valgrind did not run: {err}");
        assert!(out.status.success(), "valgrind {} {args:?}: {}\n{err}", program.display(), out.status);
        assert!(err.contains("ERROR SUMMARY: 0 errors"), "{err}");
        eprintln!("valgrind {}: clean in {:.1} s", program.display(), started.elapsed().as_secs_f64());
    }
    let out = std::fs::read_to_string(&dump).unwrap();
    assert!(out.lines().count() > 40, "the dump has the answers");
    let (got, dt, window) = read_dump(&dump);
    let want = offline(Kind::Fk, 0, &case_inputs(3, Kind::Fk, dt, got.len()), window);
    assert_same(&got, &want, "under valgrind");
    check_retime_dump(&retime_dump, 1, [40.0, 1.0], 200, 0.01, "retime under valgrind");
    check_cue_dump(&cue_dump, 60, "cue under valgrind");
}

/// The cueing platform of the cue tests (tests/data/tsai2000_cue.toml).
fn cue_platform() -> String {
    repo().join("tests/data/tsai2000_cue.toml").display().to_string()
}

/// Holds a `cue.cpp --dump` of `n` samples to sgp_core's cueing of the
/// same vehicle samples (one stream at `SGP_CUE_RATE`, each platform
/// sample solved), bit for bit.
fn check_cue_dump(path: &Path, n: usize, what: &str) {
    use sgp_core::cueing::CueWorkspace;
    use sgp_core::maneuver::VehicleSample;
    use sgp_core::{limits, substructure, Workspace};
    let model = sgp_core::platform_file::load_platform(&cue_platform()).unwrap();
    let mut cws = CueWorkspace::new(&model, model.cueing(), 1.0 / sgp::SGP_CUE_RATE as f64).unwrap();
    let mut ws = Workspace::new(&model);
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut governed = 0;
    for (k, line) in text.lines().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w.len(), 7 + 39 + 3, "{what}: {line}");
        let f: Vec<u64> = w[..46].iter().map(|h| u64::from_str_radix(h, 16).unwrap()).collect();
        let x = |k: usize| f64::from_bits(f[k]);
        let v = VehicleSample { t: x(0), f: [x(1), x(2), x(3)], w: [x(4), x(5), x(6)] };
        let cued = cws.step(&v).unwrap();
        let solved = substructure::solve(&model, &mut ws, &cued.sample);
        let sol = solved.as_ref().map(|_| ws.solution());
        let check = sol.ok().map(|s| limits::check(&model, &cued.sample.x, s));
        let want = sgp_ipc::wire::SampleOut::cue(&cued, sol, check.as_ref()).cue_answer().unwrap();
        let s = &want.sample;
        let numbers: Vec<u64> = [s.t]
            .iter()
            .chain(&s.x)
            .chain(&s.xd)
            .chain(&s.xdd)
            .chain(&want.tau)
            .chain(&want.d)
            .chain(&want.delivered.f)
            .chain(&want.delivered.omega)
            .chain([want.kappa, want.condition].iter())
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(&f[7..], &numbers[..], "{what}: sample {k}");
        let ints: Vec<u32> = w[46..].iter().map(|i| i.parse().unwrap()).collect();
        assert_eq!(ints, [want.status.code(), want.flags.0, want.limits.flags], "{what}: sample {k}");
        governed += want.flags.has(sgp_core::cueing::CueFlags::GOVERNED) as usize;
    }
    assert_eq!(text.lines().count(), n, "{what}: every sample dumped");
    eprintln!("{what}: {n} samples as sgp_core's cueing, {governed} governed");
}

/// The C++ cue program through the daemon and in-process: every cued
/// sample sgp_core's cueing bit for bit, the NaN and the late sample
/// refused with the state kept (the program checks their codes; the dump
/// continuing the offline chain shows the state kept).
#[test]
fn the_cpp_cue_program_cues_as_sgp_core_bit_for_bit() {
    let p = programs();
    let scope = Scope::new("ffi-cue").serial(240);
    let platform = cue_platform();
    let _daemon = scope.daemon(&["--platform", &platform]);
    let dir = scratch_dir("ffi-c", "cue");
    for local in [false, true] {
        let dump = dir.join(format!("cue-{local}.txt"));
        let mut args = vec!["--platform", &platform, "--n", "600", "--dump", dump.to_str().unwrap()];
        if local {
            args.push("--local");
        } else {
            args.extend(["--service", &scope.service]);
        }
        let out = run(&scope, &p.cue, &args, Duration::from_secs(120));
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success() && text.contains("600 samples cued"), "{}\n{text}", out.status);
        check_cue_dump(&dump, 600, if local { "C++ cue in-process" } else { "C++ cue through the daemon" });
    }
}

/// One sample of a `retime.cpp --dump`: its 31 doubles' bits, and interval, binding, limb.
type RetimeRow = (Vec<u64>, [u64; 3]);

/// The samples a `retime.cpp --dump` wrote, and the duration's bits.
fn read_retime_dump(path: &Path) -> (u64, Vec<RetimeRow>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("a header line").split_whitespace().collect();
    assert_eq!((head[0], head[2]), ("duration", "count"), "{head:?}");
    let duration = u64::from_str_radix(head[1], 16).unwrap();
    let rows: Vec<_> = lines
        .map(|line| {
            let w: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(w.len(), 31 + 3, "{line}");
            let f = w[..31].iter().map(|h| u64::from_str_radix(h, 16).unwrap()).collect();
            (f, [0, 1, 2].map(|k| w[31 + k].parse::<u64>().unwrap()))
        })
        .collect();
    assert_eq!(rows.len(), head[3].parse::<usize>().unwrap());
    (duration, rows)
}

/// Holds a `retime.cpp --dump` to sgp_core::retime of case `case` on
/// tsai2000 under +-force N and speed m/s: the duration and every sample bit for bit.
fn check_retime_dump(path: &Path, case: u8, [force, speed]: [f64; 2], grid: usize, dt: f64, what: &str) {
    use sgp_core::retime::{retime, Binding, RetimeLimits, RetimeWorkspace};
    let model = sgp_core::Platform::preset("tsai2000").unwrap();
    let mut rws = RetimeWorkspace::new(&model, grid).unwrap();
    let mut want = Vec::new();
    let limits = RetimeLimits { force: Some([-force, force]), speed: Some(speed) };
    let core_path = sgp_core::path::Path::from_case(sgp_core::Case::new(case).unwrap());
    let report = retime(&model, &mut rws, &core_path, &limits, dt, &mut want).unwrap();
    let (duration, got) = read_retime_dump(path);
    assert_eq!(duration, report.duration.to_bits(), "{what}: duration {} s", report.duration);
    assert_eq!(got.len(), want.len(), "{what}: samples");
    for (k, ((f, tail), w)) in got.iter().zip(&want).enumerate() {
        let s = &w.sample;
        let mut numbers = vec![s.t];
        for v in [&s.x, &s.xd, &s.xdd, &w.tau, &w.d_dot] {
            numbers.extend_from_slice(v);
        }
        let bits: Vec<u64> = numbers.iter().map(|v| v.to_bits()).collect();
        assert_eq!(f, &bits, "{what}: sample {k}");
        let (binding, limb) = match w.binding {
            Binding::None => (0, 0),
            Binding::ForceMax(j) => (1, u64::from(j) + 1),
            Binding::ForceMin(j) => (2, u64::from(j) + 1),
            Binding::Speed(j) => (3, u64::from(j) + 1),
        };
        assert_eq!(*tail, [w.interval as u64, binding, limb], "{what}: sample {k}");
    }
}

#[test]
fn the_cpp_retime_program_gives_the_cores_timing_bit_for_bit() {
    let p = programs();
    // Its second of CPU would slow the timed checks of the other programs (malformed.c's connect timeout).
    let _serial = exclusive();
    let scope = Scope::new("ffi-retime");
    let dump = scratch_dir("ffi-c", "retime").join("case1.txt");
    let args = ["--case", "1", "--force-max", "40", "--speed-max", "1", "--dump", dump.to_str().unwrap()];
    let out = run(&scope, &p.retime, &args, Duration::from_secs(60));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && text.contains("retime: ok"), "{}\n{text}", out.status);
    assert!(text.contains("case 1: duration "), "{text}");
    assert!(text.contains("singular: grid point ") && text.contains("singular_pose"), "{text}");
    assert!(text.contains("back in time: row 3: t = 0.5 does not increase"), "{text}");
    eprintln!("{}", text.lines().next().unwrap_or_default());
    check_retime_dump(&dump, 1, [40.0, 1.0], sgp::SGP_RETIME_GRID, sgp::SGP_RETIME_DT, "C++ retime");
}

#[test]
fn malformed_input_from_c_gets_result_codes_and_messages() {
    let p = programs();
    let scope = Scope::new("ffi-malformed");
    let out = run(&scope, &p.malformed, &[], Duration::from_secs(30));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && text.contains("malformed: ok"), "{}\n{text}", out.status);
}

#[test]
fn the_c_controller_reports_a_killed_daemon_within_its_timeout() {
    let p = programs();
    let scope = Scope::new("ffi-c-kill").serial(120);
    let daemon = scope.daemon(&[]);
    let args = ["--service", &scope.service, "--cycles", "600000", "--timeout-ms", "250"];
    let mut child = scope.spawn(&p.c, &args, true);
    child.wait_stdout("running:", Duration::from_secs(20));
    daemon.kill();
    let killed = Instant::now();
    let out = child.finish(Duration::from_secs(10));
    let after = killed.elapsed();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("the daemon is gone"), "{err}");
    assert!(after < Duration::from_millis(250 + 500), "reported {after:?} after the kill (timeout 250 ms)");
}

#[test]
fn the_c_controller_has_help_names_its_kind_and_exits_as_the_table_says() {
    let p = programs();
    let scope = Scope::new("ffi-c-exits");
    let out = run(&scope, &p.c, &["--help"], Duration::from_secs(10));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.starts_with("usage: motion_controller") && text.contains("Exit codes:"), "{text}");
    let out = run(&scope, &p.c, &["--bogus", "1"], Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(sgp::SGP_EXIT_BAD_INPUT as i32));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown argument --bogus"));
    // No daemon on the service: 4, as sgp's table says.
    let service = format!("{}-nobody", scope.service);
    let out = run(&scope, &p.c, &["--service", &service, "--cycles", "1"], Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(sgp::SGP_EXIT_RUNTIME as i32), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(sgp::SGP_EXIT_RUNTIME, sgp_ipc::exit::RUNTIME);
    // The kind by its name.
    let out = run(&scope, &p.c, &["--local", "--kind", "fk", "--cycles", "3"], Duration::from_secs(20));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains(", kind fk, window 1,"), "{text}");
}

#[test]
fn install_c_and_pkg_config_compile_the_documented_example() {
    let (static_lib, shared_lib) = libs();
    let dir = scratch_dir("ffi-c", "install");
    // install-c.sh --from takes a directory holding libsgp.a and libsgp.so.
    let built = dir.join("built");
    std::fs::create_dir_all(&built).unwrap();
    std::fs::copy(&static_lib, built.join("libsgp.a")).unwrap();
    std::fs::copy(&shared_lib, built.join("libsgp.so")).unwrap();
    let prefix = dir.join("prefix");
    let script = repo().join("scripts/install-c.sh");
    let out = Command::new("bash").arg(&script).arg("--from").arg(&built).arg(&prefix).output().expect("bash");
    assert!(out.status.success(), "install-c.sh: {}", String::from_utf8_lossy(&out.stderr));
    let files = ["lib/libsgp.so", "lib/libsgp.a", "include/sgp.h", "include/sgp.hpp", "lib/pkgconfig/sgp.pc"];
    for f in files.iter().chain(&["lib/pkgconfig/sgp-static.pc"]) {
        assert!(prefix.join(f).is_file(), "{f} not installed");
    }
    // The documented commands (README, docs/c-api.md), with this prefix.
    let hello = repo().join("examples/c/hello.c");
    let exe = dir.join("hello");
    let compile =
        format!("cc {} $(pkg-config --cflags --libs sgp) -o {} && {}", hello.display(), exe.display(), exe.display());
    let out = Command::new("sh")
        .arg("-c")
        .arg(&compile)
        .env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig"))
        // cargo points the loader at target/<profile>/deps: the installed library must be found by itself.
        .env_remove("LD_LIBRARY_PATH")
        .output()
        .expect("sh");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{compile}: {text}");
    assert!(text.starts_with("ok, ok: tau_1 = "), "{text}");
    // sgp-static links libsgp.a: the program needs no libsgp.so (it runs
    // with the installed one removed, and records none).
    let exe_static = dir.join("hello_static");
    let compile = format!(
        "cc {} $(pkg-config --cflags --libs sgp-static) -o {} && readelf -d {}",
        hello.display(),
        exe_static.display(),
        exe_static.display()
    );
    let out = Command::new("sh")
        .arg("-c")
        .arg(&compile)
        .env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig"))
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{compile}: {text}");
    assert!(text.contains("(NEEDED)") && !text.contains("libsgp"), "{compile}: {text}");
    std::fs::remove_file(prefix.join("lib/libsgp.so")).unwrap();
    let out = Command::new(&exe_static).env_remove("LD_LIBRARY_PATH").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("ok, ok: tau_1 = "), "{out:?}");
    // A directory without the libraries (target/debug after `cargo test`):
    // the message says which command builds them.
    let empty = dir.join("debug");
    std::fs::create_dir_all(&empty).unwrap();
    let out = Command::new("bash").arg(&script).arg("--from").arg(&empty).arg(dir.join("p2")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("libsgp.a is missing: build it with `cargo build -p sgp-ffi --lib`"), "{err}");
    // docs/c-api.md ("In five minutes") shows this very file, and the
    // README's tour gives these commands.
    let page = std::fs::read_to_string(repo().join("docs/c-api.md")).unwrap();
    let source = std::fs::read_to_string(&hello).unwrap();
    assert!(page.contains(&format!("```c\n{source}```")), "docs/c-api.md's C example is not examples/c/hello.c");
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    for line in [
        "scripts/install-c.sh \"$HOME/.local/sgp\"",
        "cc examples/c/hello.c $(pkg-config --cflags --libs sgp) -o hello && ./hello",
    ] {
        assert!(readme.contains(line), "the README's C commands lack `{line}`");
    }
}

#[test]
fn sgp_hpp_compiles_without_exceptions() {
    // docs/c-api.md: the wrapper reports through sgp::Expected, so a
    // -fno-exceptions code base can use it (value() then aborts).
    let include = repo().join("client/ffi/include");
    let mut cmd = Command::new("c++");
    cmd.args(["-std=c++17", "-fno-exceptions", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-I"]).arg(&include);
    cmd.arg(repo().join("examples/cpp/motion_controller.cpp"));
    run_compiler(cmd, "examples/cpp/motion_controller.cpp with -fno-exceptions");
    let mut cmd = Command::new("c++");
    cmd.args(["-std=c++17", "-fno-exceptions", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-I"]).arg(&include);
    cmd.arg(repo().join("client/ffi/tests/c/retime.cpp"));
    run_compiler(cmd, "client/ffi/tests/c/retime.cpp with -fno-exceptions");
}
