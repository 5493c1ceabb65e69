//! `submerge vocabulary train` and `submerge describe orb-bow|hdc|onnx`: flags into one
//! call of `submerge_describe::files` each, whose summary is the line printed.

use anyhow::Result;
use submerge_describe::files::{HdcBasisFiles, HdcSource, Images, TrainParams};
use submerge_describe::hdc::HdcParams;
use submerge_describe::orb::OrbParams;

use super::args::{
    DescribeArgs, DescribeCommand, HdcArgs, ImagesArgs, OnnxArgs, OrbArgs, OrbBowArgs, TrainArgs,
    VocabularyArgs, VocabularyCommand,
};
use super::progress::Bar;

/// The images named by the flags.
fn images(a: &ImagesArgs) -> submerge_core::Result<Images> {
    Images::from_options(a.images.as_deref(), a.image_list.as_deref())
}

/// The ORB parameters of the flags (checked by the library).
fn orb_params(a: &OrbArgs) -> OrbParams {
    let mut params = OrbParams::default();
    params.features = a.features;
    params
}

/// Runs `vocabulary ...`.
pub fn vocabulary(a: &VocabularyArgs) -> Result<()> {
    match &a.command {
        VocabularyCommand::Train(t) => train_vocabulary(t),
    }
}

fn train_vocabulary(a: &TrainArgs) -> Result<()> {
    let params = TrainParams::new(a.k, a.levels, a.seed);
    let (images, orb) = (images(&a.images)?, orb_params(&a.orb));
    let summary =
        submerge_describe::files::train_vocabulary(&images, &orb, &params, &a.out, &Bar::new())?;
    println!("{summary}");
    Ok(())
}

/// Runs `describe ...`.
pub fn describe(a: &DescribeArgs) -> Result<()> {
    match &a.command {
        DescribeCommand::OrbBow(o) => orb_bow(o),
        DescribeCommand::Hdc(h) => hdc(h),
        DescribeCommand::Onnx(o) => onnx(o),
    }
}

fn orb_bow(o: &OrbBowArgs) -> Result<()> {
    let (images, orb) = (images(&o.images)?, orb_params(&o.orb));
    let summary = submerge_describe::files::orb_bow(
        &images,
        &o.vocabulary,
        &orb,
        o.dense,
        &o.out,
        &Bar::new(),
    )?;
    println!("{summary}");
    Ok(())
}

fn hdc(a: &HdcArgs) -> Result<()> {
    let params = HdcParams::new(a.dims, a.grid_x, a.grid_y, a.seed);
    let source = HdcSource::from_options(
        a.local_features.as_deref(),
        (a.images.images.as_deref(), a.images.image_list.as_deref()),
        orb_params(&a.orb),
    )?;
    let mut basis = HdcBasisFiles::default();
    basis.read = a.basis.clone();
    basis.save = a.save_basis.clone();
    let summary = submerge_describe::files::hdc(&source, params, &basis, &a.out, &Bar::new())?;
    println!("{summary}");
    Ok(())
}

#[cfg(feature = "onnx")]
fn onnx(a: &OnnxArgs) -> Result<()> {
    use submerge_describe::onnx::OnnxParams;
    let defaults = OnnxParams::default();
    let three = |v: &Option<Vec<f32>>, d: [f32; 3]| v.as_ref().map_or(d, |v| [v[0], v[1], v[2]]);
    let mut params = OnnxParams::default();
    params.size = a.size.as_ref().map(|s| (s[0], s[1]));
    params.mean = three(&a.mean, defaults.mean);
    params.std = three(&a.std, defaults.std);
    params.batch = a.batch;
    let images = images(&a.images)?;
    let summary = submerge_describe::files::onnx(&images, &a.model, &params, &a.out, &Bar::new())?;
    println!("{summary}");
    Ok(())
}

#[cfg(not(feature = "onnx"))]
fn onnx(_: &OnnxArgs) -> Result<()> {
    anyhow::bail!(
        "this submerge was built without ONNX support; build it with `cargo build --release --features onnx`"
    )
}
