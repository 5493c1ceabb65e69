//! Holistic descriptors from an ONNX model (NetVLAD, CosPlace, MixVPR, EigenPlaces, ...
//! exported from PyTorch), run by tract in pure Rust: each image is decoded to RGB,
//! resized to the model's input size as PIL's bilinear `resize` does ([`crate::resize`]),
//! scaled to `[0, 1]`, normalised per channel (`(x - mean) / std`, ImageNet's by
//! default), batched as `N x 3 x H x W` float32, and the model's output per image flattened
//! and L2-normalised.

use std::path::{Path, PathBuf};

mod scatter_nd;

use rayon::prelude::*;
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;
use tract_onnx::tract_hir::internal::DimLike;

use crate::images::ImageSource;
use submerge_core::error::{Error, Result};
use submerge_core::progress::Progress;
use submerge_core::scratch::try_for_each_in_order;

/// ImageNet's channel means (RGB), as torchvision normalises.
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet's channel standard deviations (RGB).
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// How images become the model's input.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct OnnxParams {
    /// `(height, width)` of the input; `None` takes the model's own, when it is fixed.
    pub size: Option<(usize, usize)>,
    /// Channel means subtracted after scaling to `[0, 1]`.
    pub mean: [f32; 3],
    /// Channel standard deviations divided by.
    pub std: [f32; 3],
    /// Images per inference call (when the model's batch axis is dynamic). 1 by default:
    /// the calls run in parallel, one per thread, and tract runs a batch of 8 slower per
    /// image than 8 calls of one (measured on ResNet-50 and MobileNetV3, BENCHMARKS.md).
    pub batch: usize,
}

impl Default for OnnxParams {
    fn default() -> Self {
        OnnxParams {
            size: None,
            mean: IMAGENET_MEAN,
            std: IMAGENET_STD,
            batch: 1,
        }
    }
}

impl OnnxParams {
    /// Fails unless the means are finite, the deviations positive, and a batch holds an
    /// image.
    pub fn validate(&self) -> Result<()> {
        if self.std.iter().any(|s| !(s.is_finite() && *s > 0.0))
            || self.mean.iter().any(|m| !m.is_finite())
        {
            return Err(Error::parameters(
                &["mean", "std"],
                "`mean` and `std`: expected finite means and positive standard deviations".into(),
            ));
        }
        if self.batch == 0 {
            return Err(Error::parameter(
                "batch",
                "expected at least one image per batch",
            ));
        }
        Ok(())
    }
}

/// A model ready to run on batches of images.
pub struct OnnxModel {
    plan: Arc<TypedRunnableModel>,
    /// Images per call.
    pub batch: usize,
    /// `(height, width)` of the input.
    pub size: (usize, usize),
    /// Dimensions of a descriptor (the model's output per image, flattened).
    pub dims: usize,
    params: OnnxParams,
    path: PathBuf,
}

/// An error of tract's as one line: its whole chain of causes (`{e:#}` joins them with
/// `: `), where the first line alone often names only the node that failed, not why.
fn model_error(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    let message = format!("{e:#}").replace('\n', "; ");
    Error::file(path, format!("{what}: {message}"))
}

/// What reading a model failed at: its external weights file when that is missing (the
/// dynamo exporter writes `MODEL.onnx.data` beside the model), or the model, which a user
/// may have confused with that weights file.
fn read_failure(path: &Path, e: &TractError) -> &'static str {
    let missing = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
    });
    if missing && format!("{e:#}").contains("external data") {
        "cannot read the ONNX model's weights, which it keeps in a separate file (external \
         data, as `torch.onnx.export` writes `MODEL.onnx.data`): keep it beside the model, \
         under the name it was written with"
    } else if path.extension().is_some_and(|x| x == "data") {
        "cannot read the ONNX model: this looks like its weights file (MODEL.onnx.data); give \
         the model itself (MODEL.onnx), with this file beside it"
    } else {
        "cannot read the ONNX model"
    }
}

/// tract's ONNX reader, set for what `torch.onnx.export` writes: its shape hints
/// (`value_info`) are ignored, since the dynamo exporter (PyTorch 2.9 and later) annotates
/// intermediate tensors with the symbolic batch, which tract cannot unify with the batch
/// the model is run at (the shapes are inferred from the input instead); and `ScatterND`
/// takes negative constant indices.
fn onnx_reader() -> tract_onnx::Onnx {
    let mut reader = tract_onnx::onnx().with_ignore_value_info(true);
    scatter_nd::register(&mut reader.op_register);
    reader
}

/// The fixed size of each input axis (`None` where the axis is dynamic or unknown).
fn input_axes(fact: &InferenceFact) -> Option<Vec<Option<usize>>> {
    if fact.shape.is_open() {
        return None;
    }
    Some(
        fact.shape
            .dims()
            .map(|d| d.concretize().and_then(|d| d.as_usize()))
            .collect(),
    )
}

/// The model's one input, checked to be float32 `N x 3 x H x W`: its axes (`None` where
/// dynamic).
fn checked_input(
    path: &Path,
    model: &InferenceModel,
) -> Result<(InferenceFact, Vec<Option<usize>>)> {
    let inputs = model.inputs.len();
    if inputs != 1 {
        return Err(Error::file(
            path,
            format!("expected a model with one input (the images), found {inputs}"),
        ));
    }
    let fact = model
        .input_fact(0)
        .map_err(|e| model_error(path, "cannot read the model's input", e))?
        .clone();
    let wrong = |why: &str| wrong_input(path, &fact, why);
    let axes = input_axes(&fact).unwrap_or_else(|| vec![None; 4]);
    if axes.len() != 4 {
        return Err(wrong(&format!("it has {} axes", axes.len())));
    }
    if let Some(c) = axes[1]
        && c != 3
    {
        return Err(wrong(&format!("it has {c} channels")));
    }
    if let Some(t) = fact.datum_type.concretize()
        && t != f32::datum_type()
    {
        return Err(wrong(&format!("its element type is {t:?}, not float32")));
    }
    Ok((fact, axes))
}

/// Why the input of shape `fact` is not what a model of images needs.
fn wrong_input(path: &Path, fact: &InferenceFact, why: &str) -> Error {
    let shape_text = format!("{:?}", fact.shape).replace('\n', " ");
    Error::file(
        path,
        format!(
            "the model's input has shape {shape_text}; expected N x 3 x H x W (batch, RGB channels, height, width): {why}"
        ),
    )
}

/// The input's height and width: `size` where given (equal to the model's where it fixes
/// them), else the model's.
fn input_size(
    path: &Path,
    params: &OnnxParams,
    fact: &InferenceFact,
    axes: &[Option<usize>],
) -> Result<(usize, usize)> {
    let wrong = |why: &str| wrong_input(path, fact, why);
    let size = match (params.size, axes[2], axes[3]) {
        (Some((h, w)), Some(mh), Some(mw)) if (h, w) != (mh, mw) => {
            return Err(wrong(&format!(
                "`size` {h} {w} differs from the model's fixed {mh} x {mw}"
            )));
        }
        (Some(s), _, _) => s,
        (None, Some(h), Some(w)) => (h, w),
        (None, _, _) => {
            return Err(Error::file(
                path,
                "the model's input height and width are dynamic; give them with `size` H W",
            ));
        }
    };
    if size.0 == 0 || size.1 == 0 {
        return Err(Error::parameter(
            "size",
            "expected a positive height and width",
        ));
    }
    Ok(size)
}

/// The model typed for `batch x 3 x H x W` and optimised, with the length of its
/// descriptors (its first output, `batch x D`).
fn prepared(
    path: &Path,
    model: InferenceModel,
    batch: usize,
    size: (usize, usize),
) -> Result<(Arc<TypedRunnableModel>, usize)> {
    let typed = model
        .with_input_fact(0, f32::fact([batch, 3, size.0, size.1]).into())
        .and_then(|m| m.into_optimized())
        .map_err(|e| {
            model_error(
                path,
                &format!(
                    "cannot prepare the model for {batch} x 3 x {} x {}",
                    size.0, size.1
                ),
                e,
            )
        })?;
    let outputs = typed.outputs.len();
    if outputs == 0 {
        return Err(Error::file(path, "the model has no output"));
    }
    let out_fact = typed
        .output_fact(0)
        .map_err(|e| model_error(path, "cannot read the model's output", e))?;
    let out_shape: Option<Vec<usize>> = out_fact.shape.as_concrete().map(|s| s.to_vec());
    let dims = match out_shape.as_deref() {
        Some([b, rest @ ..]) if *b == batch && !rest.is_empty() => rest.iter().product(),
        _ => {
            return Err(Error::file(
                path,
                format!(
                    "expected the model's first output to be {batch} x D (one descriptor per image), found {:?}",
                    out_fact.shape
                ),
            ));
        }
    };
    let plan = typed
        .into_runnable()
        .map_err(|e| model_error(path, "cannot prepare the model", e))?;
    Ok((plan, dims))
}

impl OnnxModel {
    /// Loads and checks a model: one float input of `N x 3 x H x W`.
    pub fn load(path: &Path, params: &OnnxParams) -> Result<Self> {
        let model = onnx_reader()
            .model_for_path(path)
            .map_err(|e| model_error(path, read_failure(path, &e), e))?;
        let (fact, axes) = checked_input(path, &model)?;
        let size = input_size(path, params, &fact, &axes)?;
        let batch = axes[0].unwrap_or(params.batch.max(1));
        let (plan, dims) = prepared(path, model, batch, size)?;
        Ok(OnnxModel {
            plan,
            batch,
            size,
            dims,
            params: params.clone(),
            path: path.to_path_buf(),
        })
    }

    /// The normalised `3 x H x W` input of one image (channel-major, as the model takes it).
    pub fn input_of(&self, rgb: image::RgbImage) -> Result<Vec<f32>> {
        let (h, w) = self.size;
        let rgb = if (rgb.width() as usize, rgb.height() as usize) == (w, h) {
            rgb
        } else {
            crate::resize::resize_bilinear(&rgb, w as u32, h as u32)
        };
        let mut out = vec![0f32; 3 * h * w];
        for (i, p) in rgb.pixels().enumerate() {
            for c in 0..3 {
                let x = f32::from(p.0[c]) / 255.0;
                out[c * h * w + i] = (x - self.params.mean[c]) / self.params.std[c];
            }
        }
        Ok(out)
    }

    /// The model's output for up to `batch` images into `out` (`images.len() x dims`), one
    /// L2-normalised float32 row each (a batch that is not full is padded with zeros, whose
    /// outputs are dropped).
    pub fn run_batch(
        &self,
        images: &ImageSource,
        batch: std::ops::Range<usize>,
        out: &mut [f32],
    ) -> Result<()> {
        let (h, w) = self.size;
        let per = 3 * h * w;
        let mut data = vec![0f32; self.batch * per];
        for (k, i) in batch.clone().enumerate() {
            data[k * per..(k + 1) * per].copy_from_slice(&self.input_of(images.rgb(i)?)?);
        }
        let input = tract_ndarray::Array4::from_shape_vec((self.batch, 3, h, w), data)
            .map_err(|e| model_error(&self.path, "cannot build the input", e))?;
        let result = self
            .plan
            .run(tvec!(Tensor::from(input).into()))
            .map_err(|e| model_error(&self.path, "inference failed", e))?;
        let view = result[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| model_error(&self.path, "expected a float32 output", e))?;
        let flat: Vec<f32> = view.iter().copied().collect();
        let rows = flat.chunks(self.dims).zip(out.chunks_mut(self.dims));
        for (k, (r, o)) in rows.take(batch.len()).enumerate() {
            if let Some(c) = r.iter().position(|v| !v.is_finite()) {
                return Err(Error::file(
                    &images.name(batch.start + k),
                    format!("the model's output has a non-finite value at dimension {c}"),
                ));
            }
            let norm = r
                .iter()
                .map(|&v| f64::from(v) * f64::from(v))
                .sum::<f64>()
                .sqrt();
            let scale = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            o.iter_mut()
                .zip(r)
                .for_each(|(o, &v)| *o = (f64::from(v) * scale) as f32);
        }
        Ok(())
    }

    /// The descriptors of all images, in order, float32 row-major (`images x dims`): batches
    /// run in parallel, each writing its rows in place (on failure, the error of the first
    /// failing batch).
    pub fn describe(&self, images: &ImageSource, progress: &dyn Progress) -> Result<Vec<f32>> {
        progress.start("ONNX descriptors", images.len() as u64);
        let mut out = vec![0f32; images.len() * self.dims];
        let n = images.len();
        let batches = out.par_chunks_mut(self.batch * self.dims).enumerate();
        let done = try_for_each_in_order(
            batches,
            || (),
            |(k, rows), ()| {
                if progress.cancelled() {
                    return Err(Error::Cancelled);
                }
                let batch = k * self.batch..((k + 1) * self.batch).min(n);
                let count = batch.len();
                self.run_batch(images, batch, rows)?;
                progress.advance(count as u64);
                Ok(())
            },
        );
        progress.finish();
        done.map(|()| out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model of `tests/data` prepared for batches of 2 by `reader`, or tract's error.
    fn prepare(reader: tract_onnx::Onnx, name: &str) -> std::result::Result<(), String> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/data")
            .join(name);
        let model = reader.model_for_path(&path).map_err(|e| format!("{e:#}"))?;
        let fact = model.input_fact(0).map_err(|e| format!("{e:#}"))?.clone();
        let dims: Vec<usize> = fact
            .shape
            .dims()
            .skip(1)
            .filter_map(|d| d.concretize()?.to_usize().ok())
            .collect();
        let input = f32::fact([2, dims[0], dims[1], dims[2]]);
        model
            .with_input_fact(0, input.into())
            .and_then(|m| m.into_optimized())
            .map(|_| ())
            .map_err(|e| format!("{e:#}"))
    }

    #[test]
    fn tract_alone_refuses_what_the_reader_is_set_for() {
        // The dynamo export's `value_info` carries the symbolic batch.
        let e = prepare(tract_onnx::onnx(), "gem_cnn_dynamo.onnx").unwrap_err();
        assert!(e.contains("unify"), "{e}");
        // The TorchScript export of the SALAD head has a ScatterND with index -1.
        let plain = tract_onnx::onnx().with_ignore_value_info(true);
        let e = prepare(plain, "salad_torchscript.onnx").unwrap_err();
        assert!(e.contains("out of bounds"), "{e}");
        for name in [
            "gem_cnn_dynamo.onnx",
            "salad_torchscript.onnx",
            "salad_dynamo.onnx",
        ] {
            prepare(onnx_reader(), name).unwrap();
        }
    }

    #[test]
    fn model_errors_keep_the_whole_chain_on_one_line() {
        let e = anyhow_chain();
        let line = model_error(Path::new("m.onnx"), "cannot prepare", e).to_string();
        assert_eq!(line, "m.onnx: cannot prepare: outer: middle: root cause");
    }

    fn anyhow_chain() -> TractError {
        TractError::msg("root cause")
            .context("middle")
            .context("outer")
    }
}
