//! The `--record` flags shared by `trihelper run` and `trihelper eval`.

use std::path::PathBuf;
use trihelper_runtime::recording::{LogCompression, RecordOptions};

#[derive(clap::Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Record every message that crosses a stage boundary to this MCAP file (multi-process
    /// runtime only; see docs/recording.md). An existing file is an error.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Streams to record, comma-separated (`all`, or e.g. `obs,camera,depth,gt,status,end,action`).
    #[arg(long, default_value = "all", value_name = "LIST")]
    pub record_streams: String,
    /// Draw the map picture (`/map/semantic`) every N map views; 0 = never.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub record_map_every: u32,
    /// Record the large streams (images, ground truth, segmentation, map) only every N-th step:
    /// smaller logs to look at, which cannot be replayed.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub record_subsample: u32,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd", value_name = "ALGO")]
    pub record_compression: String,
}

impl RecordArgs {
    pub fn options(&self) -> anyhow::Result<Option<RecordOptions>> {
        let Some(path) = &self.record else {
            return Ok(None);
        };
        let mut o = RecordOptions::new(path);
        o.set_streams(&self.record_streams)?;
        o.map_image_every = self.record_map_every;
        anyhow::ensure!(
            self.record_subsample >= 1,
            "--record-subsample must be at least 1"
        );
        o.subsample = self.record_subsample;
        o.compression = self.record_compression.parse::<LogCompression>()?;
        if path.exists() {
            anyhow::bail!(
                "{} exists; choose another --record path or remove it (a log is never appended to)",
                path.display()
            );
        }
        Ok(Some(o))
    }
}
