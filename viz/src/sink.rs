//! Where the recording goes: an `.rrd` file, a viewer over gRPC, or a viewer spawned here.

use rerun::{RecordingStream, RecordingStreamBuilder};
use std::path::PathBuf;

/// Application id of every DRACO 3 recording.
pub const APP_ID: &str = "draco3";

/// A rerun sink (`--save`, `--connect`, `--spawn`).
#[derive(Debug, Clone)]
pub enum Sink {
    /// Write an `.rrd` file.
    Save(PathBuf),
    /// Stream to a viewer over gRPC (`rerun+http://HOST:9876/proxy`).
    Connect(String),
    /// Start the `rerun` viewer found in PATH and stream to it.
    Spawn,
}

impl Sink {
    /// Open a recording on this sink with the default [`crate::blueprint`].
    pub fn open(&self) -> anyhow::Result<RecordingStream> {
        let b = RecordingStreamBuilder::new(APP_ID)
            .with_default_blueprint(crate::blueprint::default_blueprint());
        Ok(match self {
            Sink::Save(p) => b.save(p)?,
            Sink::Connect(url) => b.connect_grpc_opts(url.clone())?,
            Sink::Spawn => b.spawn()?,
        })
    }
}
