//! # meshsal
//!
//! Multi-scale mesh saliency by low-rank and sparse analysis in shape feature space
//! (the paper in `shared/paper/`; every open point is fixed in `shared/DESIGN.md`).
//!
//! Per vertex a two-level (original + spectral low-frequency model, Eq. 1), multi-scale
//! (iso-contours of the biharmonic distance field, Eq. 2–3) shape descriptor is built; the
//! feature matrix is decomposed by GoDec (Eq. 5) into low-rank + sparse parts, and local and
//! global saliency are read off the sparse part (Eq. 7–8).

// Numeric kernels index several arrays by one loop variable, and `!(x > 0.0)` is how NaN
// is rejected on purpose; neither lint helps here.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod baselines;
pub mod biharmonic;
pub mod cancel;
pub mod descriptor;
pub mod error;
pub mod io;
pub mod linalg;
pub mod lowrank;
pub mod mesh;
pub mod operators;
pub mod progress;
pub mod render;
pub mod saliency;
pub mod segmentation;
pub mod shape_context;
pub mod smoothing;
pub mod spectrum;
pub mod stats;
pub mod testdata;

pub use error::{Error, ErrorKind, Result};
pub use mesh::TriMesh;
pub use progress::Progress;
