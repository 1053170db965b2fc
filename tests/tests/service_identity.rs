//! The platform's identity on the service (docs/wire.md, "Services",
//! service attributes): two real daemons serving tsai2000 and desk6, clients
//! that require one or the other, `sgpd --echo`, a service of another build
//! without the attributes, a daemon that would take over a service held for
//! another platform, and `sgp solve|fk|forward --remote --platform`.

use std::time::{Duration, Instant};

use sgp_client::client::{Client, ClientOptions, ConnectError, PlatformId, Serves};
use sgp_core::platform_file::load_platform;
use sgp_core::{Case, Platform};
use sgp_ipc::wait::WaitMode;
use sgp_tests::{bin, data, serial, stderr, Scope};

const TSAI: &str = "tsai2000 (2a4bcacadc49)";
const DESK: &str = "desk6 (fd5b9b67bd4c)";

fn tsai() -> PlatformId {
    PlatformId::of(&Platform::preset("tsai2000").unwrap())
}

fn desk() -> PlatformId {
    PlatformId::of(&load_platform(&data("desk6.toml").display().to_string()).unwrap())
}

fn options(require: Option<PlatformId>) -> ClientOptions {
    ClientOptions {
        wait: WaitMode::Spin.into(),
        connect_timeout: Duration::from_secs(5),
        require_platform: require,
        ..Default::default()
    }
}

#[test]
fn a_client_requiring_a_platform_connects_only_to_a_daemon_serving_it() {
    let _serial = serial("require-platform", 90);
    let (a, b) = (Scope::in_process("ident-tsai"), Scope::in_process("ident-desk"));
    let desk_toml = data("desk6.toml").display().to_string();
    let tsai_daemon = a.daemon(&["--wait", "spin"]);
    let desk_daemon = b.daemon(&["--wait", "spin", "--platform", &desk_toml]);
    assert_eq!(tsai().to_string(), TSAI);
    assert_eq!(desk().to_string(), DESK);

    // Any client reads what the daemon serves.
    let c = Client::connect(&a.service, options(None)).unwrap();
    assert_eq!(c.platform(), Some(&tsai()));
    assert_eq!(c.serves(), Ok(&Serves::Physics(tsai())));
    drop(c);

    // Requiring the right platform connects, and the daemon answers.
    let sample = Case::new(1).unwrap().samples(11)[5];
    let mut c = Client::connect(&a.service, options(Some(tsai()))).unwrap();
    assert_eq!(c.platform(), Some(&tsai()));
    assert!(c.inverse(&sample, Duration::from_secs(2)).is_ok());
    drop(c);
    let c = Client::connect(&b.service, options(Some(desk()))).unwrap();
    assert_eq!(c.platform().map(|p| p.name.as_str()), Some("desk6"));
    assert_eq!(c.platform(), Some(&desk()));
    drop(c);

    // Requiring the other is refused at once (not after the timeout),
    // naming both platforms.
    for (scope, served, required) in [(&a, tsai(), desk()), (&b, desk(), tsai())] {
        let started = Instant::now();
        let err = Client::connect(&scope.service, options(Some(required.clone()))).unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(2), "{:?}", started.elapsed());
        let msg = err.to_string();
        match err {
            ConnectError::PlatformMismatch { service, served: s, required: r } => {
                assert_eq!((service, *s, *r), (scope.service.clone(), served.clone(), required.clone()));
            }
            other => panic!("expected PlatformMismatch, got {other:?}"),
        }
        assert!(msg.contains(&format!("serves {served}, not {required}")), "{msg}");
    }
    // A bare hash (no name): the message shows the short hash.
    let err = Client::connect(&a.service, options(Some(desk().hash.into()))).unwrap_err();
    assert!(matches!(err, ConnectError::PlatformMismatch { .. }), "{err:?}");
    assert!(err.to_string().contains(&format!("serves {TSAI}, not platform fd5b9b67bd4c")), "{err}");

    // The command line: `--platform desk6` against the tsai2000 daemon is
    // refused at connect, exit 4, naming both, writing nothing; the desk6
    // daemon serves it. fk and forward --remote take --platform the same way.
    for (command, flag, file) in
        [("solve", "--trajectory", "p1.csv"), ("fk", "--lengths", "p1_kin.csv"), ("forward", "--input", "fd/p1_fd.csv")]
    {
        let input = data(file).display().to_string();
        let on =
            |s: &Scope| s.sgp(&[command, "--platform", &desk_toml, flag, &input, "--remote", "--service", &s.service]);
        let refused = on(&a);
        let err = stderr(&refused);
        assert_eq!(refused.status.code(), Some(i32::from(sgp_ipc::exit::RUNTIME)), "{command}: {err}");
        assert!(err.contains(&format!("serves {TSAI}, not {DESK}")), "{command}: {err}");
        assert!(refused.stdout.is_empty(), "{command}");
        let served = on(&b);
        assert!(served.status.success(), "{command}: {}", stderr(&served));
    }
    // The other way round, with the default --platform (tsai2000).
    let solve = b.sgp(&["solve", "--case", "1", "--remote", "--service", &b.service]);
    assert_eq!(solve.status.code(), Some(4), "{}", stderr(&solve));
    assert!(stderr(&solve).contains(&format!("serves {DESK}, not {TSAI}")), "{}", stderr(&solve));

    tsai_daemon.stop();
    desk_daemon.stop();
}

#[test]
fn the_echo_server_claims_no_platform_and_is_refused_when_one_is_required() {
    let scope = Scope::in_process("ident-echo").serial(60);
    let echo = scope.daemon(&["--echo", "--wait", "spin"]);
    let c = Client::connect(&scope.service, options(None)).unwrap();
    assert_eq!(c.platform(), None);
    assert_eq!(c.serves(), Ok(&Serves::Echo));
    drop(c);
    let err = Client::connect(&scope.service, options(Some(tsai()))).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ConnectError::PlatformUnknown { .. }), "{err:?}");
    assert!(msg.contains("echo") && msg.contains(&format!("this client requires {TSAI}")), "{msg}");
    let solve = scope.sgp(&["solve", "--case", "1", "--remote", "--service", &scope.service]);
    assert_eq!(solve.status.code(), Some(4));
    assert!(stderr(&solve).contains("sgpd --echo"), "{}", stderr(&solve));
    echo.stop();
}

/// A service as an sgpd of another build (before the attributes) made it:
/// the same types, settings and readiness, no attributes.
#[test]
fn a_daemon_without_the_attributes_is_refused_when_a_platform_is_required() {
    use sgp_ipc::service;
    let scope = Scope::in_process("ident-old").serial(60);
    let node = service::node("old-build-sgpd").unwrap();
    // The wire's types and flags, without the attributes of this build.
    let rr = service::builder(&node, &scope.service).unwrap().create().unwrap();
    let _server = service::server_port(&rr).unwrap();
    let req = service::create_events(&node, &service::request_ready_name(&scope.service), 4).unwrap();
    let _resp = service::create_events(&node, &service::response_ready_name(&scope.service), 4).unwrap();
    let _listener = req.listener_builder().create().unwrap();

    let c = Client::connect(&scope.service, options(None)).unwrap();
    assert_eq!(c.platform(), None);
    assert!(c.serves().is_err_and(|why| why.to_string().contains("another build")), "{:?}", c.serves());
    drop(c);
    let err = Client::connect(&scope.service, options(Some(desk()))).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ConnectError::PlatformUnknown { .. }), "{err:?}");
    assert!(msg.contains("another build") && msg.contains(&format!("this client requires {DESK}")), "{msg}");
    // A daemon that finds it (what a client that creates instead of opening
    // leaves) says that no sgpd made it, and blames no earlier sgpd.
    let out = scope.command(&bin("sgpd")).args(["--service", &scope.service]).output().unwrap();
    let why = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "{why}");
    assert!(why.contains("carries no sgp attributes, so no sgpd of this build created it"), "{why}");
    assert!(why.contains("a client created it instead of opening it"), "{why}");
    assert!(!why.contains("earlier sgpd"), "{why}");
}

/// The attributes cannot change while a service exists, and a service
/// outlives its daemon while clients hold it: a daemon serving another
/// platform must not take it over (its clients checked the first one).
#[test]
fn a_daemon_cannot_take_over_a_service_held_for_another_platform() {
    let scope = Scope::in_process("ident-takeover").serial(90);
    let desk_toml = data("desk6.toml").display().to_string();
    let sgpd = |args: &[&str]| {
        let mut all = vec!["--service", &scope.service];
        all.extend_from_slice(args);
        scope.command(&bin("sgpd")).args(all).output().unwrap()
    };
    let first = scope.daemon(&["--wait", "spin"]);
    // Alive: refused as a second daemon, naming what the first serves.
    let out = sgpd(&["--platform", &desk_toml]);
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("another sgpd already serves `{}`, as {TSAI}", scope.service)),
        "{}",
        stderr(&out)
    );
    let mut client = Client::connect(&scope.service, options(Some(tsai()))).unwrap();
    first.stop();
    // Gone, but the client holds the service: desk6 and echo are refused...
    for args in [vec!["--platform", desk_toml.as_str()], vec!["--echo"]] {
        let out = sgpd(&args);
        assert_eq!(out.status.code(), Some(4), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(&format!(
                "service `{}` is still held by clients of an earlier sgpd that served {TSAI}",
                scope.service
            )),
            "{}",
            stderr(&out)
        );
    }
    // ...and tsai2000 again serves it; the client reconnects, still requiring it.
    let again = scope.daemon(&["--wait", "spin"]);
    client.reconnect().unwrap();
    assert_eq!(client.platform(), Some(&tsai()));
    let sample = Case::new(2).unwrap().samples(11)[3];
    assert!(client.inverse(&sample, Duration::from_secs(2)).is_ok());
    drop(client);
    again.stop();
    // Once nobody holds it, the service goes and any platform may create it.
    let desk_daemon = scope.daemon(&["--platform", &desk_toml]);
    let c = Client::connect(&scope.service, options(Some(desk()))).unwrap();
    assert_eq!(c.platform(), Some(&desk()));
    drop(c);
    desk_daemon.stop();
}
