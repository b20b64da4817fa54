//! One label per line per input face, the format COSEG's `gt/*.seg` and most tools read:
//! `txt` 0-based (as labels.json and met's generic layout), `seg` 1-based (as COSEG).

use crate::error::{Error, Result};
use std::path::Path;

/// `--format`: the plain-text label file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TextFormat {
    /// 0-based labels, one per line (met's generic data set layout reads these back).
    Txt,
    /// 1-based labels, one per line (COSEG `.seg`).
    Seg,
}

impl TextFormat {
    pub fn extension(self) -> &'static str {
        match self {
            TextFormat::Txt => "txt",
            TextFormat::Seg => "seg",
        }
    }
}

/// Write `labels` (0-based) to `path`, one per line.
pub fn write(path: &Path, labels: &[u32], format: TextFormat) -> Result<()> {
    let base = match format {
        TextFormat::Txt => 0,
        TextFormat::Seg => 1,
    };
    crate::atomic::write_with(path, |w| {
        for &l in labels {
            writeln!(w, "{}", l as u64 + base).map_err(|e| Error::io(path, e))?;
        }
        Ok(())
    })
}
