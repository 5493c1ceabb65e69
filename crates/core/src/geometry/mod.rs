//! Geometry of poses and point sets, one concern per module:
//! - `pose` ([`Pose`]): rigid poses (construction from the input formats, interpolation, the angle
//!   between two orientations);
//! - `sim3` ([`Sim3`], [`umeyama`], [`Ate`]): similarity transforms, Umeyama's least-squares fit between point sets, and
//!   the absolute trajectory error after it;
//! - [`projection`]: principal spreads of a point set and its projections onto a plane;
//! - `neighbours` ([`PlaceIndex`], [`RadiusIndex`]): the "same place" search (positions within `eps_dist`, orientations
//!   within `eps_rot`) through a k-d tree.

pub(crate) mod neighbours;
pub(crate) mod pose;
pub mod projection;
pub(crate) mod sim3;
pub(crate) mod umeyama;

pub use neighbours::{PlaceIndex, RadiusIndex, SamePlace};
pub use pose::Pose;
pub use sim3::Sim3;
pub use umeyama::{Ate, ate_rmse, umeyama};
