#![no_main]
//! `Bundle::from_bytes` on arbitrary bytes; a bundle that passes is described as `met inspect`
//! would (which indexes its tensors by its metadata).

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(b) = met::bundle::Bundle::from_bytes(data, Path::new("fuzz.safetensors")) {
        let _ = met::inspect::describe(&b);
    }
});
