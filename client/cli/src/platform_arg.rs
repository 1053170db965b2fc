//! `--platform` as most commands take it: a built-in platform's name or a
//! platform TOML file (docs/platforms.md), loaded and validated by
//! [`sgp_core::platform_file::load_platform`]. A command whose platform
//! flag means more (retime, cue, report: the file's `[limits]` apply)
//! declares its own, with that said in its help.

use clap::Args;
use sgp_core::platform_file::{load_platform, PlatformError};
use sgp_core::Platform;

/// `--platform`, flattened into a command's arguments.
#[derive(Debug, Clone, Args)]
pub struct PlatformArg {
    /// Built-in platform name (tsai2000) or a platform TOML file.
    #[arg(id = "platform", long = "platform", default_value = "tsai2000", value_name = "tsai2000|FILE.toml")]
    pub name: String,
}

impl PlatformArg {
    /// The platform named, loaded and validated.
    pub fn load(&self) -> Result<Platform, PlatformError> {
        load_platform(&self.name)
    }
}
