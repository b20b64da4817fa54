#![no_main]
//! The model-directory loader on arbitrary files: the input is `config.json`, a NUL byte, then
//! `model.safetensors` (JSON has no NUL, so the split is unambiguous).

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let (config, weights) = (&data[..split], data.get(split + 1..).unwrap_or(&[]));
    let _ = met::checkpoint::from_bytes(
        config,
        weights,
        Path::new("fuzz-model"),
        &candle_core::Device::Cpu,
    );
});
