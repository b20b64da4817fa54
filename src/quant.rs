//! How a model's weights are stored on disk: f32 as trained, f16, or 8 bits a value in
//! ggml's Q8_0 layout (blocks of [`BLOCK`] values along the last dimension, each an i8 times
//! the block's f16 scale, absmax / 127), at about a quarter of f32's size.
//!
//! A Q8_0 tensor `name` of shape `[.., c]` is stored as two safetensors tensors: `name`,
//! `I8 [.., c]`, and `name` + [`SCALE_SUFFIX`], `F16 [.., c / 32]`; numpy reads it back as
//! `q.reshape(.., c // 32, 32) * scale[.., None]`. Tensors whose last dimension is not a
//! multiple of 32 (biases of odd widths, the input embedding) stay f16.
//!
//! Why by hand: candle's Q8_0 (`candle_core::quantized`) has the same arithmetic, and a test
//! checks that it dequantizes to the same values, but it loads raw blocks without checking
//! their length or alignment (`ggml_file::qtensor_from_ggml`), which a file from a user must
//! not reach; and safetensors has no block type, while I8 + F16 is readable by any reader.

use crate::error::{Error, Result};
use candle_core::{DType, Device, Tensor};

/// Values per Q8_0 block (ggml's `QK8_0`).
pub const BLOCK: usize = 32;

/// Name suffix of the scales tensor of a Q8_0 tensor.
pub const SCALE_SUFFIX: &str = ".q8_scale";

/// Storage of exported weights (`met::builtin::export`, `export_builtin --storage`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Storage {
    /// Half precision: half of f32's size.
    #[default]
    F16,
    /// ggml's Q8_0 where the shape allows (8.5 bits a value), f16 elsewhere.
    Q8,
}

/// One tensor as safetensors stores it (dtype, shape, little-endian bytes).
pub struct Stored {
    pub dtype: safetensors::Dtype,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
}

impl safetensors::View for &Stored {
    fn dtype(&self) -> safetensors::Dtype {
        self.dtype
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> std::borrow::Cow<'_, [u8]> {
        std::borrow::Cow::Borrowed(&self.data)
    }
    fn data_len(&self) -> usize {
        self.data.len()
    }
}

/// Named tensors as `storage` stores them (one or, for Q8_0, two tensors each).
pub fn store(tensors: &[(String, Tensor)], storage: Storage) -> Result<Vec<(String, Stored)>> {
    let mut out = Vec::new();
    for (name, t) in tensors {
        let quantized = match storage {
            Storage::Q8 => quantize(t)?,
            Storage::F16 => None,
        };
        match quantized {
            Some((q, scales)) => {
                let q = Stored {
                    dtype: safetensors::Dtype::I8,
                    shape: t.dims().to_vec(),
                    data: q.iter().map(|&v| v as u8).collect(),
                };
                out.push((name.clone(), q));
                out.push((format!("{name}{SCALE_SUFFIX}"), half(&scales)?));
            }
            None => out.push((name.clone(), half(t)?)),
        }
    }
    Ok(out)
}

fn half(t: &Tensor) -> Result<Stored> {
    let t = t.to_dtype(DType::F16)?;
    Ok(Stored {
        dtype: safetensors::Dtype::F16,
        shape: t.dims().to_vec(),
        data: safetensors::View::data(&t).into_owned(),
    })
}

/// Q8_0 of `t` (any float dtype, at least 2 dimensions, the last a multiple of [`BLOCK`]):
/// the i8 values in `t`'s order and the scales, `[.., c / 32]` (f32, to be stored as f16).
/// None for a tensor of another shape. ggml's arithmetic: scale = absmax / 127, value =
/// round(x / scale) (0 for an all-zero block), the scale then rounded to f16.
pub fn quantize(t: &Tensor) -> Result<Option<(Vec<i8>, Tensor)>> {
    let dims = t.dims();
    let Some(&c) = dims.last() else {
        return Ok(None);
    };
    if dims.len() < 2 || c == 0 || c % BLOCK != 0 {
        return Ok(None);
    }
    let values = t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?;
    let mut q = Vec::with_capacity(values.len());
    let mut scales = Vec::with_capacity(values.len() / BLOCK);
    for block in values.chunks_exact(BLOCK) {
        let amax = block.iter().fold(0f32, |m, x| m.max(x.abs()));
        let d = amax / 127.0;
        let id = if d == 0.0 { 0.0 } else { 1.0 / d };
        q.extend(block.iter().map(|x| (x * id).round() as i8));
        scales.push(d);
    }
    let mut scale_dims = dims.to_vec();
    *scale_dims.last_mut().unwrap_or(&mut 0) = c / BLOCK;
    let scales = Tensor::from_vec(scales, scale_dims, &Device::Cpu)?;
    Ok(Some((q, scales)))
}

/// The f32 values of a stored Q8_0 tensor: `q` as read (`I8`, `shape`) and its `scales`
/// (any float dtype). `name` and `path` name it in errors; the scales' shape is checked
/// against `shape` before anything is computed.
pub fn dequantize(
    q: &[u8],
    shape: &[usize],
    scales: &Tensor,
    name: &str,
    path: &std::path::Path,
) -> Result<Tensor> {
    let bad = |msg: String| Error::input(path, format!("tensor `{name}`: {msg}"));
    let c = shape.last().copied().unwrap_or(0);
    let mut want = shape.to_vec();
    if let Some(last) = want.last_mut() {
        *last = c / BLOCK;
    }
    if shape.len() < 2 || c == 0 || c % BLOCK != 0 || scales.dims() != want.as_slice() {
        return Err(bad(format!(
            "I8 of shape {shape:?} needs `{name}{SCALE_SUFFIX}` of shape [.., last / {BLOCK}] \
             ({want:?}), found {:?}",
            scales.dims()
        )));
    }
    let scales = scales
        .to_dtype(DType::F32)?
        .flatten_all()?
        .to_vec1::<f32>()?;
    let values: Vec<f32> = q
        .chunks_exact(BLOCK)
        .zip(&scales)
        .flat_map(|(block, &d)| block.iter().map(move |&v| d * (v as i8) as f32))
        .collect();
    Ok(Tensor::from_vec(values, shape, &Device::Cpu)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::quantized::{GgmlDType, QTensor};

    fn ramp(shape: &[usize]) -> Tensor {
        let n: usize = shape.iter().product();
        // Values of mixed signs and magnitudes, with one all-zero block.
        let v: Vec<f32> = (0..n)
            .map(|i| {
                if i < BLOCK {
                    0.0
                } else {
                    ((i * 7919) % 1000) as f32 / 250.0 - 2.0
                }
            })
            .collect();
        Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
    }

    #[test]
    fn dequantized_values_equal_candles_q8_0() {
        let t = ramp(&[6, 64]);
        let (q, scales) = quantize(&t).unwrap().unwrap();
        let scales = scales.to_dtype(DType::F16).unwrap();
        let bytes: Vec<u8> = q.iter().map(|&v| v as u8).collect();
        let ours = dequantize(&bytes, &[6, 64], &scales, "w", "m".as_ref()).unwrap();
        let theirs = QTensor::quantize(&t, GgmlDType::Q8_0)
            .unwrap()
            .dequantize(&Device::Cpu)
            .unwrap();
        let diff = (ours - &theirs).unwrap().abs().unwrap().max_all().unwrap();
        assert_eq!(diff.to_scalar::<f32>().unwrap(), 0.0);
        // And within half a step of the values quantized (the scale's f16 rounding aside).
        let err = (theirs - &t).unwrap().abs().unwrap().max_all().unwrap();
        assert!(
            err.to_scalar::<f32>().unwrap() <= 2.0 / 127.0 * 0.51,
            "{err}"
        );
    }

    #[test]
    fn tensors_of_other_shapes_stay_f16() {
        let stored = store(
            &[
                ("b".into(), ramp(&[64])),
                ("e".into(), ramp(&[4, 28])),
                ("w".into(), ramp(&[2, 32])),
            ],
            Storage::Q8,
        )
        .unwrap();
        let kinds: Vec<(&str, safetensors::Dtype, &[usize])> = stored
            .iter()
            .map(|(k, s)| (k.as_str(), s.dtype, s.shape.as_slice()))
            .collect();
        use safetensors::Dtype::{F16, I8};
        assert_eq!(
            kinds,
            [
                ("b", F16, &[64][..]),
                ("e", F16, &[4, 28][..]),
                ("w", I8, &[2, 32][..]),
                ("w.q8_scale", F16, &[2, 1][..])
            ]
        );
    }

    #[test]
    fn scales_of_the_wrong_shape_are_refused() {
        let scales = Tensor::zeros((2, 2), DType::F16, &Device::Cpu).unwrap();
        let e = dequantize(&[0; 64], &[2, 32], &scales, "w", "m.safetensors".as_ref())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.safetensors") && e.contains("`w.q8_scale`"),
            "{e}"
        );
        let e = dequantize(&[0; 60], &[2, 30], &scales, "w", "m".as_ref()).unwrap_err();
        assert!(e.to_string().contains("I8 of shape [2, 30]"), "{e}");
    }

    #[test]
    fn a_file_with_an_i8_tensor_but_no_scales_is_refused_in_one_line() {
        let stored = store(&[("w".into(), ramp(&[2, 32]))], Storage::Q8).unwrap();
        let path: &std::path::Path = "m.safetensors".as_ref();
        let read = |s: &[(String, Stored)]| {
            let bytes = crate::checkpoint::tensors_to_bytes_with(s, None).unwrap();
            crate::checkpoint::tensors_from_bytes(&bytes, path, &Device::Cpu)
        };
        let t = read(&stored).unwrap();
        assert_eq!(t.keys().collect::<Vec<_>>(), ["w"]);
        let e = read(&stored[..1]).unwrap_err().to_string();
        assert!(
            e.contains("m.safetensors") && e.contains("`w` is I8 without its scales"),
            "{e}"
        );
        let e = read(&stored[1..]).unwrap_err().to_string();
        assert!(e.contains("`w.q8_scale` scales no I8 tensor `w`"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}
