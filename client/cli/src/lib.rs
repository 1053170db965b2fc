//! `sgp-cli`: the `sgp` command line.
//!
//! - `sgp bench` is the crate `sgp-bench` (the profiler: harness, workers,
//!   reports, plots); `main` calls it. Every plot draws with `sgp-plot`.
//! - [`summary`], [`solve_plot`]: what `sgp solve` reports.
//! - [`cue_cmd`]: `sgp cue`, motion cueing of a vehicle's motion (classical washout and the force-aware sgp algorithm).
//! - [`demo_cmd`]: `sgp demo`, the main job in one command.
//! - [`solve_cmd`]: `sgp solve`.
//! - [`fk_cmd`], [`forward_cmd`]: `sgp fk` and `sgp forward`, forward kinematics and forward dynamics of a table.
//! - [`load`]: `sgp load`, a checking load generator (one client process).
//! - [`platform_arg`]: `--platform` as most commands take it (a built-in name or a TOML file).
//! - [`platform_cmd`]: `sgp platform`, a platform's name, content hash and summary.
//! - [`wire_cmd`]: `sgp wire`, the protocol as JSON or as the Python module.
//! - [`remote`]: `--remote`, asking a running sgpd instead (here, or through a bridge with `--zenoh`).
//! - `bridge` (feature `zenoh`, on by default): `sgp bridge zenoh`, the daemon's services over Zenoh.
//! - [`workspace_cmd`], [`heatmap`]: `sgp workspace`, the reachable-workspace maps and their heat maps.
//! - [`report_cmd`], [`report`], [`report_plot`]: `sgp report`, the sizing report (figures, verdicts, page).
//! - [`sweep_cmd`]: `sgp sweep`, design sweeps: checks its arguments and hands over to `python3 -m sgp.sweep` (Dask).
//! - [`top`]: `sgp top`, the live view of running daemons (and `--once`, `--json`).
//! - [`output`]: the output CSV and the plot of a command, checked before solving.
//! - [`exit`]: how `sgp` ends: `sgp_ipc::exit::Failure` (shared with the profiler) to an exit code.

#[cfg(feature = "zenoh")]
pub mod bridge;
pub mod cue_cmd;
pub mod demo_cmd;
pub mod exit;
pub mod fk_cmd;
pub mod forward_cmd;
pub mod heatmap;
pub mod load;
pub mod output;
pub mod peak;
pub mod platform_arg;
pub mod platform_cmd;
pub mod remote;
pub mod report;
pub mod report_cmd;
pub mod report_plot;
pub mod retime_cmd;
pub mod simulate_cmd;
pub mod solve_cmd;
pub mod solve_plot;
pub mod summary;
pub mod sweep_cmd;
pub mod top;
pub mod wire_cmd;
pub mod workspace_cmd;
