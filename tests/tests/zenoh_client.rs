//! The remote client against a bridge that answers wrongly: a fake bridge
//! in the test process (a Zenoh session on loopback with the bridge's
//! queryables) replies as the test asks, which no real bridge does.

use std::time::Duration;

use sgp_client::calls::Calls;
use sgp_client::remote::protocol;
use sgp_client::remote::{RemoteClient, RemoteOptions, RemoteWaitError};
use sgp_core::Platform;
use sgp_ipc::attributes::PlatformId;
use sgp_ipc::wire::{Kind, SampleIn, SampleOut};
use sgp_ipc::wire_bytes::RequestFrame;
use sgp_tests::Scope;
use zenoh::Wait;

/// A reply that is not this request's answer (another seq, another
/// client's tag, another count, too few answers) is refused as a mismatch,
/// never taken as the answer: a fake bridge in this process answers the
/// platform query as the bridge does, and each request with the header the
/// test asks for.
#[test]
fn a_reply_that_is_not_this_requests_answer_is_refused_as_a_mismatch() {
    use sgp_client::client::CallError;
    use sgp_ipc::wire::ResponseHeader;
    use std::sync::atomic::{AtomicU8, Ordering};
    let scope = Scope::new("zenoh-mismatch").watched(120);
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let endpoints = sgp_client::remote::config::Endpoints { listen: vec![endpoint.clone()], ..Default::default() };
    let session = zenoh::open(sgp_client::remote::config::bridge(&endpoints).unwrap()).wait().unwrap();
    let model = Platform::preset("tsai2000").unwrap();
    let description = protocol::describe(&sgp_ipc::attributes::Serves::Physics(PlatformId::of(&model)));
    let _platform = session
        .declare_queryable(protocol::platform_key(&scope.service))
        .callback(move |q| {
            let _ = q.reply(q.key_expr().clone(), description.clone()).wait();
        })
        .wait()
        .unwrap();
    // 0: the answer; 1: another seq; 2: another tag; 3: another count; 4:
    // an answer short, and the count saying so; 5: an answer short, the
    // count the request's.
    let tamper = std::sync::Arc::new(AtomicU8::new(0));
    let mode = tamper.clone();
    let _inverse = session
        .declare_queryable(protocol::kind_key(&scope.service, Kind::Inverse))
        .callback(move |q| {
            let bytes = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
            let frame = RequestFrame::decode(&bytes).unwrap();
            let n = frame.samples().len();
            let (seq, tag) = (frame.header.seq, frame.header.tag);
            let mut h = ResponseHeader { seq, tag, count: n as u32, kind: Kind::Inverse.code(), ..Default::default() };
            let mut answers = vec![SampleOut::default(); n];
            match mode.load(Ordering::SeqCst) {
                1 => h.seq += 1,
                2 => h.tag ^= 1,
                3 => h.count += 1,
                4 => {
                    answers.pop();
                    h.count -= 1;
                }
                5 => {
                    answers.pop();
                }
                _ => {}
            }
            let mut out = Vec::new();
            sgp_ipc::wire_bytes::encode_response(&h, &answers, &mut out);
            let _ = q.reply(q.key_expr().clone(), out).wait();
        })
        .wait()
        .unwrap();
    let mut options = RemoteOptions::new(&endpoint);
    options.connect_timeout = Duration::from_secs(5);
    options.require_platform = Some(PlatformId::of(&model));
    let mut c = RemoteClient::connect(&scope.service, options).unwrap();
    let samples = [SampleIn::default(); 2];
    let mut out = [SampleOut::default(); 2];
    let h = c.call_window(Kind::Inverse, 0, &samples, Duration::from_secs(5), &mut out).unwrap();
    assert_eq!(h.count, 2, "the untampered reply is the answer");
    let modes =
        [(1, "another seq"), (2, "another tag"), (3, "another count"), (4, "an answer short"), (5, "one answer")];
    for (mode, what) in modes {
        tamper.store(mode, Ordering::SeqCst);
        let e = c.call_window(Kind::Inverse, 0, &samples, Duration::from_secs(5), &mut out).unwrap_err();
        assert!(matches!(e, CallError::Wait(RemoteWaitError::Mismatch { .. })), "{what}: {e}");
    }
    tamper.store(0, Ordering::SeqCst);
    c.call_window(Kind::Inverse, 0, &samples, Duration::from_secs(5), &mut out).unwrap();
}
