//! Cameras framed automatically from a bounding box.
//!
//! ## Conventions
//! The model's frame is given by its *up* axis ([`Up`], `+y` by default). With `+y` up the
//! model's front faces `+z` and its right is `+x` (the usual graphics convention); with `+z` up
//! (scanners, CAD, Blender) the front faces `−y` and the right is `+x`. Generally
//! `right × up = front`.
//!
//! A [`View`] names the side of the bounding box the camera is on, looking at its centre:
//!
//! | view | camera on the side of | image up |
//! |---|---|---|
//! | `front` | +front | up |
//! | `back` | −front | up |
//! | `right` | +right | up |
//! | `left` | −right | up |
//! | `top` | +up | −front (the model's front at the bottom of the image) |
//! | `bottom` | −up | +front |
//! | `orbit:AZ,EL` | azimuth AZ° from front towards right, elevation EL° towards up | up |
//!
//! Screen coordinates are pixels with the origin at the top-left corner of the image, `x` to
//! the right and `y` down; the centre of pixel `(i, j)` is at `(i + 0.5, j + 0.5)`.
//! [`Camera::project`] also returns a *depth key* that grows towards the viewer and is affine
//! in screen space (view-space `z` for orthographic, `1/distance` for perspective), normalised to
//! `[0, 1]` over the framed bounding box, so a z-buffer keeps the largest key.

use crate::error::{Error, Result};
use crate::mesh::{cross, dot, norm, scale, sub};
use std::fmt;
use std::str::FromStr;

/// The model's up axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Up {
    /// `+y` up, front `+z`, right `+x` (default).
    #[default]
    PosY,
    /// `−y` up, front `−z`, right `+x`.
    NegY,
    /// `+z` up, front `−y`, right `+x`.
    PosZ,
    /// `−z` up, front `+y`, right `+x`.
    NegZ,
    /// `+x` up, front `+z`, right `−y`.
    PosX,
    /// `−x` up, front `+z`, right `+y`.
    NegX,
}

impl Up {
    /// The model frame `(right, up, front)` in world coordinates (orthonormal, right-handed).
    pub fn frame(self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let n = |a: [f64; 3]| scale(a, -1.0);
        match self {
            Up::PosY => (x, y, z),
            Up::NegY => (x, n(y), n(z)),
            Up::PosZ => (x, z, n(y)),
            Up::NegZ => (x, n(z), y),
            Up::PosX => (n(y), x, z),
            Up::NegX => (y, n(x), z),
        }
    }
}

impl FromStr for Up {
    type Err = Error;
    /// `y`, `+y`, `-y`, `z`, `+z`, `-z`, `x`, `+x`, `-x`.
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "y" | "+y" => Up::PosY,
            "-y" => Up::NegY,
            "z" | "+z" => Up::PosZ,
            "-z" => Up::NegZ,
            "x" | "+x" => Up::PosX,
            "-x" => Up::NegX,
            _ => {
                return Err(Error::usage(format!(
                    "unknown up axis '{s}' (expected +y, -y, +z, -z, +x or -x)"
                )));
            }
        })
    }
}

/// Where the camera looks from (see the module docs for the convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View {
    Front,
    Back,
    Left,
    Right,
    Top,
    Bottom,
    /// Azimuth (degrees, from front towards right) and elevation (degrees, towards up).
    Orbit {
        azimuth: f64,
        elevation: f64,
    },
}

impl View {
    /// The six axis views in the order of a multi-view sheet.
    pub const AXES: [View; 6] = [
        View::Front,
        View::Back,
        View::Left,
        View::Right,
        View::Top,
        View::Bottom,
    ];

    /// The lower-case name (`front`, …, `orbit:30,20`), as parsed by `FromStr`.
    pub fn name(&self) -> String {
        match self {
            View::Front => "front".into(),
            View::Back => "back".into(),
            View::Left => "left".into(),
            View::Right => "right".into(),
            View::Top => "top".into(),
            View::Bottom => "bottom".into(),
            View::Orbit { azimuth, elevation } => format!("orbit:{azimuth},{elevation}"),
        }
    }

    /// Unit direction from the target to the eye, and the image-up hint, in world coordinates.
    pub fn directions(&self, up: Up) -> ([f64; 3], [f64; 3]) {
        let (r, u, f) = up.frame();
        let n = |a: [f64; 3]| scale(a, -1.0);
        match *self {
            View::Front => (f, u),
            View::Back => (n(f), u),
            View::Right => (r, u),
            View::Left => (n(r), u),
            View::Top => (u, n(f)),
            View::Bottom => (n(u), f),
            View::Orbit { azimuth, elevation } => {
                let (az, el) = (azimuth.to_radians(), elevation.to_radians());
                let horiz = [
                    az.sin() * r[0] + az.cos() * f[0],
                    az.sin() * r[1] + az.cos() * f[1],
                    az.sin() * r[2] + az.cos() * f[2],
                ];
                let d = [
                    el.cos() * horiz[0] + el.sin() * u[0],
                    el.cos() * horiz[1] + el.sin() * u[1],
                    el.cos() * horiz[2] + el.sin() * u[2],
                ];
                // Looking straight down or up: use the horizontal direction as image up.
                let hint = if el.cos().abs() < 1e-6 {
                    scale(horiz, -el.sin().signum())
                } else {
                    u
                };
                (d, hint)
            }
        }
    }
}

impl fmt::Display for View {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl FromStr for View {
    type Err = Error;
    /// `front`, `back`, `left`, `right`, `top`, `bottom`, or `orbit:AZ,EL` (degrees).
    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim().to_ascii_lowercase();
        Ok(match s.as_str() {
            "front" => View::Front,
            "back" => View::Back,
            "left" => View::Left,
            "right" => View::Right,
            "top" => View::Top,
            "bottom" => View::Bottom,
            _ => {
                let bad = || {
                    Error::usage(format!(
                        "unknown view '{s}' (expected front, back, left, right, top, bottom or \
                         orbit:AZ,EL in degrees)"
                    ))
                };
                let rest = s.strip_prefix("orbit:").ok_or_else(bad)?;
                let (a, e) = rest.split_once(',').ok_or_else(bad)?;
                let azimuth: f64 = a.trim().parse().map_err(|_| bad())?;
                let elevation: f64 = e.trim().parse().map_err(|_| bad())?;
                if !azimuth.is_finite() || !elevation.is_finite() {
                    return Err(bad());
                }
                View::Orbit { azimuth, elevation }
            }
        })
    }
}

/// Parses a comma-separated list of views, e.g. `front,back,orbit:30,20` (an `orbit:` entry
/// takes the next number as its elevation; `orbit:30;20` works too).
pub fn parse_views(s: &str) -> Result<Vec<View>> {
    let tokens: Vec<&str> = s
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    let mut views = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i].replace(';', ",");
        if t.to_ascii_lowercase().starts_with("orbit:") && !t.contains(',') && i + 1 < tokens.len()
        {
            views.push(format!("{t},{}", tokens[i + 1]).parse()?);
            i += 2;
        } else {
            views.push(t.parse()?);
            i += 1;
        }
    }
    if views.is_empty() {
        return Err(Error::usage("no views given"));
    }
    Ok(views)
}

/// Orthographic or perspective projection.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Projection {
    #[default]
    Orthographic,
    /// Perspective with this vertical field of view in degrees (in (0, 170)).
    Perspective { fov_deg: f64 },
}

/// A camera fitted to a bounding box and an image size.
#[derive(Clone, Debug)]
pub struct Camera {
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
    pub projection: Projection,
    /// The point the camera looks at (the bounding-box centre).
    pub target: [f64; 3],
    /// Orthonormal camera basis in world coordinates: image right, image up, and `back`
    /// (from the target towards the eye).
    pub right: [f64; 3],
    pub up: [f64; 3],
    pub back: [f64; 3],
    /// Orthographic: pixels per world unit. Perspective: focal length in pixels.
    pub focal: f64,
    /// Perspective: distance from the eye to the target (unused for orthographic).
    pub distance: f64,
    /// Affine map of the raw depth (view `z`, or `1/distance`) to the `[0, 1]` depth key.
    depth_offset: f64,
    depth_scale: f64,
}

impl Camera {
    /// Frames the box `(lo, hi)` seen from `view` so that all eight corners project inside the
    /// `width × height` image with `margin` (≥ 1, e.g. 1.05 = 5% border) around the tightest
    /// fit.
    ///
    /// - `lo`, `hi` box corners (e.g. from [`crate::TriMesh::bbox`])
    /// - errors on a zero-size image, a non-finite box or an invalid field of view
    pub fn frame(
        (lo, hi): ([f64; 3], [f64; 3]),
        view: View,
        up: Up,
        projection: Projection,
        width: u32,
        height: u32,
        margin: f64,
    ) -> Result<Camera> {
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                [
                    if i & 1 == 0 { lo[0] } else { hi[0] },
                    if i & 2 == 0 { lo[1] } else { hi[1] },
                    if i & 4 == 0 { lo[2] } else { hi[2] },
                ]
            })
            .collect();
        Camera::frame_points(&corners, view, up, projection, width, height, margin)
    }

    /// Frames the points `P` (#P by 3, e.g. a mesh's vertices) seen from `view`: all project
    /// inside the image with `margin` around the tightest fit. Orthographic: the projected
    /// extent is centred in the image; perspective: the image is centred on the points'
    /// bounding-box centre. For the six axis views and orthographic projection this equals
    /// framing the points' bounding box; for oblique views it is tighter.
    ///
    /// - errors on no points, non-finite points, a zero-size image or an invalid field of view
    pub fn frame_points(
        points: &[[f64; 3]],
        view: View,
        up: Up,
        projection: Projection,
        width: u32,
        height: u32,
        margin: f64,
    ) -> Result<Camera> {
        if width == 0 || height == 0 {
            return Err(Error::usage("image size must be at least 1×1"));
        }
        if points.is_empty() {
            return Err(Error::invalid("nothing to frame: no vertices"));
        }
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid("mesh has non-finite vertex positions"));
        }
        let margin = if margin.is_finite() && margin >= 1.0 {
            margin
        } else {
            1.0
        };
        let mut lo = points[0];
        let mut hi = points[0];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut target = scale(crate::mesh::add(lo, hi), 0.5);
        let (back, hint) = view.directions(up);
        let back = scale(back, 1.0 / norm(back));
        let mut right = cross(hint, back);
        if norm(right) < 1e-9 {
            // The hint is parallel to the view direction: pick any perpendicular.
            let alt = if back[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            right = cross(alt, back);
        }
        let right = scale(right, 1.0 / norm(right));
        let cup = cross(back, right);
        let view_coords = |target: [f64; 3]| -> Vec<[f64; 3]> {
            points
                .iter()
                .map(|&p| {
                    let d = sub(p, target);
                    [dot(d, right), dot(d, cup), dot(d, back)]
                })
                .collect()
        };
        let mut pts = view_coords(target);
        let diag = norm(sub(hi, lo));
        // A degenerate (single point) set still gets a finite frame.
        let tiny = if diag > 0.0 { diag * 1e-9 } else { 1e-9 };
        let (w, h) = (width as f64, height as f64);
        let fold = |k: usize, pts: &[[f64; 3]]| {
            pts.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                    (a.min(c[k]), b.max(c[k]))
                })
        };
        let mut cam = Camera {
            width,
            height,
            projection,
            target,
            right,
            up: cup,
            back,
            focal: 1.0,
            distance: 0.0,
            depth_offset: 0.0,
            depth_scale: 1.0,
        };
        match projection {
            Projection::Orthographic => {
                // Centre the projected extent.
                let (x0, x1) = fold(0, &pts);
                let (y0, y1) = fold(1, &pts);
                target = crate::mesh::add(
                    target,
                    crate::mesh::add(scale(right, 0.5 * (x0 + x1)), scale(cup, 0.5 * (y0 + y1))),
                );
                cam.target = target;
                pts = view_coords(target);
                let hx = pts.iter().map(|c| c[0].abs()).fold(tiny, f64::max);
                let hy = pts.iter().map(|c| c[1].abs()).fold(tiny, f64::max);
                cam.focal = (w / (2.0 * hx)).min(h / (2.0 * hy)) / margin;
                let (zmin, zmax) = fold(2, &pts);
                cam.set_depth_range(zmin, zmax);
            }
            Projection::Perspective { fov_deg } => {
                if !(fov_deg > 0.0 && fov_deg < 170.0) {
                    return Err(Error::usage(format!(
                        "field of view must be in (0, 170) degrees, got {fov_deg}"
                    )));
                }
                let tan_y = (fov_deg.to_radians() / 2.0).tan();
                let focal = (h / 2.0) / tan_y;
                let tan_x = (w / 2.0) / focal;
                let (tx, ty) = (tan_x / margin, tan_y / margin);
                let mut d = pts
                    .iter()
                    .map(|c| (c[2] + c[0].abs() / tx).max(c[2] + c[1].abs() / ty))
                    .fold(f64::NEG_INFINITY, f64::max);
                let (zmin, zmax) = fold(2, &pts);
                d = d.max(zmax + diag.max(tiny) * 1e-3);
                cam.focal = focal;
                cam.distance = d;
                cam.set_depth_range(1.0 / (d - zmin), 1.0 / (d - zmax));
            }
        }
        Ok(cam)
    }

    fn set_depth_range(&mut self, raw_far: f64, raw_near: f64) {
        let span = raw_near - raw_far;
        self.depth_offset = raw_far;
        self.depth_scale = if span > 0.0 && span.is_finite() {
            1.0 / span
        } else {
            1.0
        };
    }

    /// The eye position (perspective) or, for orthographic, the target moved back by one
    /// bounding radius (only its direction matters there).
    pub fn eye(&self) -> [f64; 3] {
        let d = match self.projection {
            Projection::Orthographic => 1.0,
            Projection::Perspective { .. } => self.distance,
        };
        crate::mesh::add(self.target, scale(self.back, d))
    }

    /// Projects the world point `p` to `[x, y, depth]`: pixel coordinates (origin top-left,
    /// `y` down) and the depth key (larger = nearer, in [0, 1] inside the framed box), plus the
    /// perspective interpolation weight `1/distance` (1 for orthographic) as the 4th entry.
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> [f64; 4] {
        let d = sub(p, self.target);
        let (x, y, z) = (dot(d, self.right), dot(d, self.up), dot(d, self.back));
        let (cx, cy) = (self.width as f64 / 2.0, self.height as f64 / 2.0);
        match self.projection {
            Projection::Orthographic => [
                cx + self.focal * x,
                cy - self.focal * y,
                (z - self.depth_offset) * self.depth_scale,
                1.0,
            ],
            Projection::Perspective { .. } => {
                let inv = 1.0 / (self.distance - z);
                [
                    cx + self.focal * x * inv,
                    cy - self.focal * y * inv,
                    (inv - self.depth_offset) * self.depth_scale,
                    inv,
                ]
            }
        }
    }

    /// Unit vector from the world point `p` towards the viewer.
    #[inline]
    pub fn to_viewer(&self, p: [f64; 3]) -> [f64; 3] {
        match self.projection {
            Projection::Orthographic => self.back,
            Projection::Perspective { .. } => {
                let v = sub(self.eye(), p);
                let n = norm(v);
                if n > 0.0 {
                    scale(v, 1.0 / n)
                } else {
                    self.back
                }
            }
        }
    }
}
