//! One bench client: its connections (one per target), its recorders and
//! its measuring loop. Runs in the `sgp bench` process itself for one
//! client, or in a `sgp bench-worker` process each for several.

use super::error::SessionError;
use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Duration;

use sgp_core::platform_file::load_platform;
use sgp_core::trajectory::CASE_DURATION;
use sgp_core::{Case, Sample};
use sgp_ipc::realtime;
use sgp_ipc::wait::WaitPolicy;

use sgp_client::client::{Client, ClientOptions, PlatformId};
use sgp_client::requests::request_inputs;

use super::harness::{Amount, Harness, LoopConfig, Recorder, Target};
use super::result::ClientResult;
use sgp_client::pacing::Pacing;

/// Everything a bench client needs to know.
#[derive(Debug, Clone)]
pub struct SessionSpec {
    /// 1-based client number.
    pub client: usize,
    /// The service of each target it measures.
    pub services: Vec<(Target, String)>,
    /// Wait strategy.
    pub wait: WaitPolicy,
    /// The trajectory.
    pub case: Case,
    /// The platform the requests are made for (the forward and fk inputs
    /// come from its inverse solve).
    pub platform: String,
    /// The loop's settings.
    pub config: LoopConfig,
    /// Pin the client's thread here.
    pub cpu: Option<usize>,
    /// Monotonic origin of the time series (the parent's start).
    pub origin_ns: u64,
}

/// One period of `case`, sampled at the pacing rate (closed loop: 1 kHz).
pub fn samples(case: Case, pacing: Pacing) -> Vec<Sample> {
    let dt = pacing.period().unwrap_or(Duration::from_millis(1)).as_secs_f64();
    let n = ((CASE_DURATION / dt).round() as usize).clamp(1, 100_000);
    let traj = case.trajectory();
    (0..n).map(|k| traj.sample(k as f64 * dt)).collect()
}

/// A connected bench client.
#[derive(Debug)]
pub struct Session {
    client: usize,
    harness: Harness,
    ports: Vec<(Target, Client, Recorder)>,
}

impl Session {
    /// Pins the thread (best effort, reported), connects to every target.
    /// `done` counts completed requests for the progress display.
    pub fn connect(spec: &SessionSpec, done: Arc<AtomicU64>) -> Result<Self, SessionError> {
        if let Some(cpu) = spec.cpu {
            if let Err(e) = realtime::pin_to_cpu(cpu) {
                eprintln!("bench client {}: could not set {}: {}", spec.client, e.what, e.why);
            }
        }
        let model = load_platform(&spec.platform).map_err(SessionError::Platform)?;
        let options =
            ClientOptions { wait: spec.wait, connect_timeout: Duration::from_secs(5), ..ClientOptions::default() };
        let mut ports = Vec::with_capacity(spec.services.len());
        for (target, service) in &spec.services {
            // The daemon must serve the platform the requests are made for
            // (the echo server serves none).
            let require_platform = target.is_daemon().then(|| PlatformId::of(&model));
            let client = Client::connect(service, ClientOptions { require_platform, ..options.clone() })
                .map_err(|source| SessionError::Connect { target: *target, source })?;
            ports.push((*target, client, Recorder::new(spec.origin_ns)));
        }
        let inputs = request_inputs(spec.config.kind, &model, &samples(spec.case, spec.config.pacing));
        let harness = Harness::new(spec.config, inputs, done);
        Ok(Self { client: spec.client, harness, ports })
    }

    /// Runs one block against `target`.
    pub fn run(&mut self, target: Target, amount: Amount) -> Result<(), SessionError> {
        let (_, client, rec) = self
            .ports
            .iter_mut()
            .find(|(t, _, _)| *t == target)
            .ok_or(SessionError::NotMeasured { client: self.client, target })?;
        Ok(self.harness.run_block(client, target, rec, amount)?)
    }

    /// What it measured.
    pub fn result(&self) -> ClientResult {
        ClientResult { client: self.client, targets: self.ports.iter().map(|(t, _, r)| (*t, r.clone())).collect() }
    }
}
