//! The methods the paper compares with (Fig. 4): Lee et al. 2005 ([`lee2005`]) and Song et
//! al. 2014 ([`song2014`]), next to the paper's own low-rank method, selected by [`Method`].

pub mod compare;
pub mod lee2005;
pub mod song2014;
pub mod spatial;

pub use lee2005::{Lee2005, Lee2005Params, lee2005, lee2005_mesh};
pub use song2014::{Song2014, Song2014Params, song2014};

use crate::error::{Error, Result};
use crate::linalg::Par;
use crate::mesh::TriMesh;
use crate::progress::Progress;
use std::fmt;
use std::str::FromStr;

/// A saliency method of `meshsal saliency --method …`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// The paper's method: low-rank + sparse analysis in shape feature space (the default).
    #[default]
    Lowrank,
    /// Lee, Varshney, Jacobs 2005: centre–surround of Gaussian-weighted mean curvature.
    Lee2005,
    /// Song, Liu, Martin, Rosin 2014: spectral irregularity of the log-Laplacian spectrum.
    Song2014,
}

impl Method {
    /// Every method, in the order of the paper's Fig. 4 (ours last there; first here).
    pub const ALL: [Method; 3] = [Method::Lowrank, Method::Lee2005, Method::Song2014];

    /// The name used on the command line, in file names (`<name>.npy`) and CSV headers.
    pub fn name(self) -> &'static str {
        match self {
            Method::Lowrank => "lowrank",
            Method::Lee2005 => "lee2005",
            Method::Song2014 => "song2014",
        }
    }

    /// The display name of figures and tables (e.g. a panel title of `meshsal figure compare`).
    pub fn title(self) -> &'static str {
        match self {
            Method::Lowrank => "Ours (low-rank)",
            Method::Lee2005 => "Lee et al. 2005",
            Method::Song2014 => "Song et al. 2014",
        }
    }

    /// A one-line description with the reference.
    pub fn describe(self) -> &'static str {
        match self {
            Method::Lowrank => "low-rank + sparse analysis in shape feature space (the paper)",
            Method::Lee2005 => "Lee, Varshney, Jacobs 2005, Mesh saliency",
            Method::Song2014 => {
                "Song, Liu, Martin, Rosin 2014, Mesh saliency via spectral processing"
            }
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown saliency method '{s}' (expected one of: lowrank, lee2005, song2014)"
                ))
            })
    }
}

/// Runs a baseline with its default parameters on a clean mesh.
///
/// - `mesh`  #V by 3 positions, #F by 3 faces (welded, as from [`crate::mesh::clean::clean`])
/// - `par`   parallelism for the eigensolver (Song); the neighbourhood loops use rayon's pool
/// - returns #V saliency values (raw, in the method's own units)
///
/// Errors: [`Method::Lowrank`] is not a baseline (usage error: the pipeline in
/// [`crate::saliency`] runs it); the methods' own input and numerical errors.
pub fn run_baseline(
    method: Method,
    mesh: &TriMesh,
    par: Par,
    progress: &Progress,
) -> Result<Vec<f64>> {
    match method {
        Method::Lowrank => Err(Error::usage(
            "lowrank is the paper's pipeline (meshsal::saliency), not a baseline",
        )),
        Method::Lee2005 => Ok(lee2005_mesh(mesh, &Lee2005Params::default(), progress)?.saliency),
        Method::Song2014 => Ok(song2014(mesh, &Song2014Params::default(), par, progress)?.saliency),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!("LEE2005".parse::<Method>().unwrap(), Method::Lee2005);
        let e = "itti".parse::<Method>().unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Usage);
        assert_eq!(Method::default(), Method::Lowrank);
    }
}
