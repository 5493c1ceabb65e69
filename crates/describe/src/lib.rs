//! # submerge-describe
//!
//! Holistic descriptors from images, for the evaluation in `submerge-core`:
//! - [`orb`]: ORB features as ORB-SLAM3 extracts them (the FAST pyramid, the quadtree
//!   distribution, the orientation, rotated BRIEF);
//! - [`bow`]: DBoW2 bags of binary words: the vocabulary and its text format, training,
//!   and the bag of words of an image;
//! - [`hdc`]: HDC aggregation of local features into one vector (Neubert and Schubert);
//! - [`onnx`] (feature `onnx`): exported neural networks run by tract, with the image
//!   preprocessing;
//! - [`images`] (image folders and lists, decoding), [`local_features`] (local features in
//!   `.npz` files) and [`holistic_file`] (one vector per image as `.npy` / `.npz`);
//! - [`files`]: each `vocabulary` and `describe` command as one call, images to file.

pub mod bow;
pub mod files;
pub mod hdc;
pub mod holistic_file;
pub mod images;
pub mod jpeg;
pub mod local_features;
#[cfg(feature = "onnx")]
pub mod onnx;
pub mod orb;
pub mod resize;
