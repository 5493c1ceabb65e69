//! `submerge vocabulary train` and `submerge describe orb-bow`: images to a vocabulary, and
//! images to ORB-BOW descriptors.

use std::path::PathBuf;

use anyhow::{Result, bail};
use submerge_core::error::plural;
use submerge_core::progress::timed;
use submerge_core::report::write_atomic;
use submerge_describe::bow::describe::{describe_images, orb_descriptors, write_bow_npz};
use submerge_describe::bow::{Vocabulary, train};
use submerge_describe::hdc::describe::{describe_local_features, describe_orb_images};
use submerge_describe::hdc::{Basis, HdcParams};
use submerge_describe::holistic_file::write_holistic_file;
use submerge_describe::images::{list_images, read_image_list, timestamps_of};
use submerge_describe::local_features::LocalFeatureSource;
use submerge_describe::orb::OrbParams;

use super::args::{
    DescribeArgs, DescribeCommand, HdcArgs, ImagesArgs, OnnxArgs, OrbArgs, OrbBowArgs, TrainArgs,
    VocabularyArgs, VocabularyCommand,
};
use super::progress::Bar;

/// The image files named by the flags.
fn image_files(a: &ImagesArgs) -> Result<Vec<PathBuf>> {
    Ok(match (&a.images, &a.image_list) {
        (Some(dir), None) => list_images(dir)?,
        (None, Some(list)) => read_image_list(list)?,
        _ => bail!("give the images as --images DIR or --image-list FILE"),
    })
}

fn orb_params(a: &OrbArgs) -> Result<OrbParams> {
    if a.features == 0 {
        bail!("--features: expected a positive number of features");
    }
    Ok(OrbParams {
        features: a.features,
        ..OrbParams::default()
    })
}

/// Runs `vocabulary ...`.
pub fn vocabulary(a: &VocabularyArgs) -> Result<()> {
    match &a.command {
        VocabularyCommand::Train(t) => train_vocabulary(t),
    }
}

fn train_vocabulary(a: &TrainArgs) -> Result<()> {
    if a.k < 2 || a.levels == 0 {
        bail!(
            "--k and --levels: expected k >= 2 and at least one level, found k = {}, levels = {}",
            a.k,
            a.levels
        );
    }
    let files = image_files(&a.images)?;
    let params = orb_params(&a.orb)?;
    let bar = Bar::new();
    let descriptors = orb_descriptors(&files, &params, &bar)?;
    let total: usize = descriptors.iter().map(Vec::len).sum();
    if total == 0 {
        bail!(
            "the {} {} no ORB features to train on",
            plural(files.len(), "image"),
            if files.len() == 1 { "has" } else { "have" }
        );
    }
    let vocabulary = timed(&bar, "k-means", || {
        train(&descriptors, a.k, a.levels, a.seed)
    });
    write_atomic(&a.out, vocabulary.to_text().as_bytes())?;
    println!(
        "trained a vocabulary of {} (k = {}, L = {}) on {} of {}: {}",
        plural(vocabulary.len(), "word"),
        a.k,
        a.levels,
        plural(total, "ORB feature"),
        plural(files.len(), "image"),
        a.out.display()
    );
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
    let files = image_files(&o.images)?;
    let params = orb_params(&o.orb)?;
    let bar = Bar::new();
    let vocabulary = timed(&bar, "read vocabulary", || Vocabulary::read(&o.vocabulary))?;
    let vectors = describe_images(&files, &vocabulary, &params, &bar)?;
    let timestamps = timestamps_of(&files);
    write_bow_npz(
        &o.out,
        &vectors,
        vocabulary.len(),
        timestamps.as_deref(),
        o.dense,
    )?;
    let empty = vectors.iter().filter(|v| v.is_empty()).count();
    println!(
        "{} over {} ({} without features){}: {}",
        plural(vectors.len(), "ORB-BOW descriptor"),
        plural(vocabulary.len(), "word"),
        plural(empty, "image"),
        if timestamps.is_some() {
            ", with timestamps from the file names"
        } else {
            ""
        },
        o.out.display()
    );
    Ok(())
}

fn hdc(a: &HdcArgs) -> Result<()> {
    let bar = Bar::new();
    let params = HdcParams {
        dims: a.dims,
        grid_x: a.grid_x,
        grid_y: a.grid_y,
        seed: a.seed,
    };
    let basis_for = |input: usize| -> Result<Basis> {
        Ok(match &a.basis {
            Some(p) => {
                let b = Basis::read(p)?;
                if b.input != input {
                    bail!(
                        "{}: the projection is for local descriptors of {} dimensions, the features have {input}",
                        p.display(),
                        b.input
                    );
                }
                b
            }
            None => timed(&bar, "projection", || Basis::new(input, params))?,
        })
    };
    let (rows, basis, timestamps, what) = match &a.local_features {
        Some(path) => {
            let source = LocalFeatureSource::open(path)?;
            let input = source.dim()?;
            if input == 0 {
                bail!("{}: no image has local features", path.display());
            }
            let basis = basis_for(input)?;
            let rows = describe_local_features(&source, &basis, &bar)?;
            (
                rows,
                basis,
                source.timestamps(),
                format!("{input}-D local features"),
            )
        }
        None => {
            if a.images.images.is_none() && a.images.image_list.is_none() {
                bail!(
                    "give the local features as --local-features PATH, or images as --images DIR or --image-list FILE"
                );
            }
            let files = image_files(&a.images)?;
            let basis = basis_for(256)?;
            let rows = describe_orb_images(&files, &orb_params(&a.orb)?, &basis, &bar)?;
            (
                rows,
                basis,
                timestamps_of(&files),
                "ORB features (bits as +1/-1)".to_string(),
            )
        }
    };
    if let Some(p) = &a.save_basis {
        write_atomic(p, &basis.npz_bytes()?)?;
    }
    let dims = basis.params.dims;
    write_holistic_file(&a.out, &rows, dims, timestamps.as_deref())?;
    let empty = rows
        .chunks(dims.max(1))
        .filter(|r| r.iter().all(|&x| x == 0.0))
        .count();
    println!(
        "{} of {dims} dimensions from {what}{}{}: {}",
        plural(rows.len() / dims.max(1), "HDC descriptor"),
        if timestamps.is_some() {
            ", with timestamps"
        } else {
            ""
        },
        if empty > 0 {
            format!(
                " ({} with fewer than two distinct features {} all zeros)",
                plural(empty, "image"),
                if empty == 1 { "is" } else { "are" }
            )
        } else {
            String::new()
        },
        a.out.display()
    );
    Ok(())
}

#[cfg(feature = "onnx")]
fn onnx(a: &OnnxArgs) -> Result<()> {
    use submerge_describe::onnx::{OnnxModel, OnnxParams};
    let files = image_files(&a.images)?;
    let defaults = OnnxParams::default();
    let three = |v: &Option<Vec<f32>>, d: [f32; 3]| v.as_ref().map_or(d, |v| [v[0], v[1], v[2]]);
    let params = OnnxParams {
        size: a.size.as_ref().map(|s| (s[0], s[1])),
        mean: three(&a.mean, defaults.mean),
        std: three(&a.std, defaults.std),
        batch: a.batch,
    };
    if params.std.iter().any(|s| !(s.is_finite() && *s > 0.0))
        || params.mean.iter().any(|m| !m.is_finite())
    {
        bail!("--mean and --std: expected finite means and positive standard deviations");
    }
    if a.batch == 0 {
        bail!("--batch: expected at least one image per batch");
    }
    let bar = Bar::new();
    let model = timed(&bar, "load model", || OnnxModel::load(&a.model, &params))?;
    let rows = model.describe(&files, &bar)?;
    let timestamps = timestamps_of(&files);
    write_holistic_file(&a.out, &rows, model.dims, timestamps.as_deref())?;
    println!(
        "{} of {} dimensions from {} ({} x {} input, batches of {}): {}",
        plural(files.len(), "descriptor"),
        model.dims,
        a.model.display(),
        model.size.0,
        model.size.1,
        model.batch,
        a.out.display()
    );
    Ok(())
}

#[cfg(not(feature = "onnx"))]
fn onnx(_: &OnnxArgs) -> Result<()> {
    bail!(
        "this submerge was built without ONNX support; build it with `cargo build --release --features onnx`"
    )
}
