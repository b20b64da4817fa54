//! `--device` of `met train`, `eval` and `predict`: the candle device the tensors live on.

use crate::error::{Error, Result};
use candle_core::Device;

/// `--device`: where tensors live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum DeviceArg {
    #[default]
    Cpu,
    /// The first CUDA GPU (needs a build with `--features cuda`).
    Cuda,
}

impl DeviceArg {
    pub fn device(self) -> Result<Device> {
        match self {
            DeviceArg::Cpu => Ok(Device::Cpu),
            #[cfg(feature = "cuda")]
            DeviceArg::Cuda => Device::new_cuda(0)
                .map_err(|e| Error::invalid(format!("cannot open CUDA device 0: {e}"))),
            #[cfg(not(feature = "cuda"))]
            DeviceArg::Cuda => Err(Error::invalid(
                "--device cuda: this met was built without CUDA; rebuild with `cargo build --release --features cuda`",
            )),
        }
    }
}
