//! A CPU triangle rasterizer: z-buffered visibility at a supersampled resolution, then
//! per-pixel Phong shading of the visible triangles and a box-filter resolve.
//!
//! ## Pipeline
//! 1. Vertices are projected by a [`Camera`] framed at `supersample ×` the output size.
//! 2. [`rasterize`] writes, per sample, the nearest triangle and its depth (a *visibility
//!    buffer*). Edge functions are evaluated exactly in 24.8 fixed point with the top-left fill
//!    rule, so triangles sharing an edge cover every sample on it exactly once (no cracks, no
//!    double cover). The image is cut into bands of rows that rayon rasterizes in parallel.
//! 3. Each output pixel shades every distinct triangle among its `s × s` samples once, at the
//!    centroid of that triangle's samples, and averages by coverage (supersampling
//!    anti-aliasing at the cost of shading ≈ one triangle per pixel).
//!
//! ## Shading
//! Per-pixel Phong: the perspective-correct interpolation of the area-weighted vertex normals
//! ([`Shading::Smooth`]) or the face normal ([`Shading::Flat`], also the fallback where the
//! interpolated normal vanishes). Lighting is two-sided — a triangle seen from its back has
//! its normals flipped — so inconsistently oriented or open meshes still shade correctly. The
//! lights are a headlight (from the eye) and a key light from the upper left, with ambient
//! light and a small Blinn–Phong highlight from the key light. Colors are uniform, per vertex
//! (interpolated, e.g. a colormapped scalar) or per face (e.g. a segmentation).

use super::camera::{Camera, Projection, Up, View};
use super::image::Image;
use crate::error::{Error, Result};
use crate::mesh::{TriMesh, add, cross, dot, norm, scale, sub};
use rayon::prelude::*;

/// Marks a sample that no triangle covers.
pub const NO_FACE: u32 = u32::MAX;

/// Subpixel precision of the rasterizer: 8 bits (1/256 sample).
const SUBPIXEL: i64 = 256;
/// A depth-key spread within one pixel above this (of the [0, 1] box depth) is a depth
/// discontinuity: the pixel's triangles are shaded separately.
const DEPTH_JUMP: f32 = 0.004;
/// Rows of samples per parallel band.
const BAND: usize = 32;
/// Projected coordinates beyond this many samples from the origin are not rasterized (keeps the
/// fixed-point edge functions inside i64; an automatically framed camera never comes close).
const GUARD: f64 = (1u64 << 21) as f64;

/// What the surface is colored with.
#[derive(Clone, Copy, Debug)]
pub enum Colors<'a> {
    /// One color everywhere.
    Uniform([u8; 3]),
    /// #V colors, interpolated across each triangle.
    PerVertex(&'a [[u8; 3]]),
    /// #F colors, constant on each triangle.
    PerFace(&'a [[u8; 3]]),
}

/// The default surface color of a plain render: a light neutral clay.
pub const CLAY: [u8; 3] = [206, 200, 190];

/// Normal interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// Per-pixel interpolated vertex normals (Phong).
    #[default]
    Smooth,
    /// Face normals.
    Flat,
}

/// What is behind the mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Background {
    #[default]
    White,
    /// Transparent (the PNG gets an alpha channel; edges are anti-aliased in alpha).
    Transparent,
    Color([u8; 3]),
}

/// Image and camera settings of one render.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Output size in pixels.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel along each axis (1 = no anti-aliasing; 3 = 9 samples per pixel).
    pub supersample: u32,
    pub projection: Projection,
    /// The model's up axis (views are defined relative to it; see [`super::camera`]).
    pub up: Up,
    pub background: Background,
    pub shading: Shading,
    /// Border around the tightest framing of the bounding box (1.05 = 5%).
    pub margin: f64,
}

impl Default for RenderOptions {
    /// 1024 × 1024, 3 × 3 supersampling, orthographic, `+y` up, white, smooth, 4% margin.
    fn default() -> Self {
        RenderOptions {
            width: 1024,
            height: 1024,
            supersample: 3,
            projection: Projection::Orthographic,
            up: Up::PosY,
            background: Background::White,
            shading: Shading::Smooth,
            margin: 1.04,
        }
    }
}

impl RenderOptions {
    /// A square `size × size` image with the other defaults.
    pub fn square(size: u32) -> Self {
        RenderOptions {
            width: size,
            height: size,
            ..Default::default()
        }
    }
}

/// The per-sample result of [`rasterize`].
///
/// - `depth` `width·height` depth keys of the nearest triangle (larger = nearer;
///   `−∞` where empty)
/// - `face` `width·height` index of the nearest triangle, [`NO_FACE`] where empty
#[derive(Clone, Debug)]
pub struct VisBuffer {
    pub width: u32,
    pub height: u32,
    pub depth: Vec<f32>,
    pub face: Vec<u32>,
}

/// A vertex in 24.8 fixed-point sample coordinates with its depth key.
#[derive(Clone, Copy)]
struct FixedVertex {
    x: i64,
    y: i64,
    z: f32,
    ok: bool,
}

fn to_fixed(p: [f64; 3]) -> FixedVertex {
    let ok = p.iter().all(|v| v.is_finite()) && p[0].abs() < GUARD && p[1].abs() < GUARD;
    if !ok {
        return FixedVertex {
            x: 0,
            y: 0,
            z: 0.0,
            ok: false,
        };
    }
    FixedVertex {
        x: (p[0] * SUBPIXEL as f64).round() as i64,
        y: (p[1] * SUBPIXEL as f64).round() as i64,
        z: p[2] as f32,
        ok: true,
    }
}

#[inline]
fn ceil_div(a: i64, b: i64) -> i64 {
    -((-a).div_euclid(b))
}

/// Sample rows `[lo, hi]` (inclusive) whose centres a triangle's y-extent can touch, clamped
/// to the image; `None` when outside.
#[inline]
fn row_span(v: [FixedVertex; 3], height: usize) -> Option<(usize, usize)> {
    let ymin = v[0].y.min(v[1].y).min(v[2].y);
    let ymax = v[0].y.max(v[1].y).max(v[2].y);
    let lo = ceil_div(ymin - SUBPIXEL / 2, SUBPIXEL).max(0);
    let hi = (ymax - SUBPIXEL / 2)
        .div_euclid(SUBPIXEL)
        .min(height as i64 - 1);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Rasterizes one triangle into the band of rows `[row0, row0 + rows)`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn raster_triangle(
    fid: u32,
    mut v: [FixedVertex; 3],
    width: usize,
    row0: usize,
    rows: usize,
    depth: &mut [f32],
    face: &mut [u32],
) {
    let area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
    if area == 0 {
        return;
    }
    if area < 0 {
        v.swap(1, 2);
    }
    let area = area.abs();
    let xmin = v[0].x.min(v[1].x).min(v[2].x);
    let xmax = v[0].x.max(v[1].x).max(v[2].x);
    let ymin = v[0].y.min(v[1].y).min(v[2].y);
    let ymax = v[0].y.max(v[1].y).max(v[2].y);
    let h = SUBPIXEL / 2;
    let i0 = ceil_div(xmin - h, SUBPIXEL).max(0);
    let i1 = (xmax - h).div_euclid(SUBPIXEL).min(width as i64 - 1);
    let j0 = ceil_div(ymin - h, SUBPIXEL).max(row0 as i64);
    let j1 = (ymax - h)
        .div_euclid(SUBPIXEL)
        .min((row0 + rows) as i64 - 1);
    if i0 > i1 || j0 > j1 {
        return;
    }
    // Edge k is opposite vertex k: from v[k+1] to v[k+2]. E_k(s) = A·sx + B·sy + C ≥ 0 inside.
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut e_start = [0i64; 3];
    let sx0 = i0 * SUBPIXEL + h;
    let sy0 = j0 * SUBPIXEL + h;
    for k in 0..3 {
        let p = v[(k + 1) % 3];
        let q = v[(k + 2) % 3];
        a[k] = -(q.y - p.y);
        b[k] = q.x - p.x;
        let e = b[k] * (sy0 - p.y) + a[k] * (sx0 - p.x);
        // Top-left rule: a sample exactly on an edge belongs to the triangle only for edges
        // with (A > 0) or (A == 0 and B > 0); the neighbour across the edge has (−A, −B).
        let tl = a[k] > 0 || (a[k] == 0 && b[k] > 0);
        e_start[k] = if tl { e } else { e - 1 };
    }
    // Depth plane over sample-centre coordinates (in samples).
    let (ax, ay) = (
        v[0].x as f64 / SUBPIXEL as f64,
        v[0].y as f64 / SUBPIXEL as f64,
    );
    let (bx, by) = (
        v[1].x as f64 / SUBPIXEL as f64,
        v[1].y as f64 / SUBPIXEL as f64,
    );
    let (cx, cy) = (
        v[2].x as f64 / SUBPIXEL as f64,
        v[2].y as f64 / SUBPIXEL as f64,
    );
    let af = area as f64 / (SUBPIXEL * SUBPIXEL) as f64;
    let (za, zb, zc) = (v[0].z as f64, v[1].z as f64, v[2].z as f64);
    let dzdx = ((zb - za) * (cy - ay) - (zc - za) * (by - ay)) / af;
    let dzdy = ((zc - za) * (bx - ax) - (zb - za) * (cx - ax)) / af;
    let step_x = a.map(|x| x * SUBPIXEL);
    let step_y = b.map(|x| x * SUBPIXEL);
    let mut e_row = e_start;
    for j in j0..=j1 {
        let zrow = za + dzdx * (i0 as f64 + 0.5 - ax) + dzdy * (j as f64 + 0.5 - ay);
        let base = (j as usize - row0) * width;
        let mut e = e_row;
        let mut inside_seen = false;
        for i in i0..=i1 {
            if (e[0] | e[1] | e[2]) >= 0 {
                inside_seen = true;
                let z = (zrow + dzdx * (i - i0) as f64) as f32;
                let idx = base + i as usize;
                if z > depth[idx] {
                    depth[idx] = z;
                    face[idx] = fid;
                }
            } else if inside_seen {
                // Convex: once past the right edge nothing more in this row.
                break;
            }
            e[0] += step_x[0];
            e[1] += step_x[1];
            e[2] += step_x[2];
        }
        e_row[0] += step_y[0];
        e_row[1] += step_y[1];
        e_row[2] += step_y[2];
    }
}

/// Rasterizes triangles given in screen space into a visibility buffer.
///
/// - `screen` #V by 3: pixel `x`, pixel `y` (origin top-left, `y` down; the centre of pixel
///   `(i, j)` is `(i + 0.5, j + 0.5)`) and a depth key (larger = nearer)
/// - `faces` #F by 3 indices into `screen` (either winding: no culling)
/// - returns the nearest face and its depth per pixel. A pixel is covered when its centre is
///   inside the triangle, or on an edge that is a top or left edge (the top-left rule).
///   Triangles with a non-finite or far out-of-range vertex (beyond 2²¹ pixels) are skipped.
///
/// Errors when a face index is out of range.
pub fn rasterize(
    screen: &[[f64; 3]],
    faces: &[[usize; 3]],
    width: u32,
    height: u32,
) -> Result<VisBuffer> {
    let n = screen.len();
    if faces.iter().any(|f| f.iter().any(|&i| i >= n)) {
        return Err(Error::invalid(
            "a face refers to a vertex that does not exist",
        ));
    }
    let fixed: Vec<FixedVertex> = screen.par_iter().map(|&p| to_fixed(p)).collect();
    Ok(rasterize_fixed(&fixed, faces, width, height))
}

fn rasterize_fixed(
    fixed: &[FixedVertex],
    faces: &[[usize; 3]],
    width: u32,
    height: u32,
) -> VisBuffer {
    let (w, h) = (width as usize, height as usize);
    let n_bands = h.div_ceil(BAND).max(1);
    // Bin faces by the bands their rows touch (in face order, so ties in depth keep the first).
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); n_bands];
    for (fi, f) in faces.iter().enumerate() {
        let v = f.map(|i| fixed[i]);
        if !(v[0].ok && v[1].ok && v[2].ok) {
            continue;
        }
        if let Some((lo, hi)) = row_span(v, h) {
            for bin in bins.iter_mut().take(hi / BAND + 1).skip(lo / BAND) {
                bin.push(fi as u32);
            }
        }
    }
    let mut depth = vec![f32::NEG_INFINITY; w * h];
    let mut face = vec![NO_FACE; w * h];
    if w > 0 && h > 0 {
        depth
            .par_chunks_mut(BAND * w)
            .zip(face.par_chunks_mut(BAND * w))
            .enumerate()
            .for_each(|(band, (d, fbuf))| {
                let row0 = band * BAND;
                let rows = d.len() / w;
                for &fi in &bins[band] {
                    let v = faces[fi as usize].map(|i| fixed[i]);
                    raster_triangle(fi, v, w, row0, rows, d, fbuf);
                }
            });
    }
    VisBuffer {
        width,
        height,
        depth,
        face,
    }
}

/// Area-weighted vertex normals (unit length; zero where every incident face is degenerate).
///
/// - `mesh` with #V vertices and #F faces
/// - returns #V by 3 normals, oriented by the faces' winding (counter-clockwise = outward)
pub fn vertex_normals(mesh: &TriMesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; mesh.n_vertices()];
    for f in &mesh.faces {
        let [a, b, c] = f.map(|i| mesh.vertices[i]);
        // |cross| = 2·area, so the sum is area weighted.
        let fnrm = cross(sub(b, a), sub(c, a));
        for &i in f {
            n[i] = add(n[i], fnrm);
        }
    }
    for v in n.iter_mut() {
        let l = norm(*v);
        if l > 0.0 {
            *v = scale(*v, 1.0 / l);
        }
    }
    n
}

/// A mesh with its colors and normals, ready to be rendered from any view.
pub struct Renderer<'a> {
    mesh: &'a TriMesh,
    colors: Colors<'a>,
    normals: Vec<[f64; 3]>,
    bbox: ([f64; 3], [f64; 3]),
    /// The vertices that faces use, when some are unused (else all of `mesh.vertices`).
    used: Option<Vec<[f64; 3]>>,
    /// Per face: index into `corner_normals` for faces at a crease, `u32::MAX` otherwise.
    corner_index: Vec<u32>,
    /// Per-corner normals of the faces at creases (see [`crease_normals`]).
    corner_normals: Vec<[[f64; 3]; 3]>,
}

/// The dihedral angle above which smooth shading keeps an edge sharp (degrees).
pub const CREASE_ANGLE: f64 = 60.0;

/// Crease-aware corner normals: at a vertex where two incident faces' normals differ by more
/// than `angle_deg`, each face corner gets the area-weighted normal of only those incident faces
/// within `angle_deg` of its own face (so CAD edges stay sharp and smooth regions stay smooth).
///
/// - `mesh` #V vertices, #F faces
/// - returns `(index, normals)`: `index` #F, `u32::MAX` for a face with no crease vertex, else
///   the row of `normals` holding its three corner normals (unit length)
pub fn crease_normals(mesh: &TriMesh, angle_deg: f64) -> (Vec<u32>, Vec<[[f64; 3]; 3]>) {
    let nv = mesh.n_vertices();
    let nf = mesh.n_faces();
    let cos_t = angle_deg.to_radians().cos();
    // Area-weighted (unnormalised) and unit face normals.
    let fw: Vec<[f64; 3]> = mesh
        .faces
        .par_iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| mesh.vertices[i]);
            cross(sub(b, a), sub(c, a))
        })
        .collect();
    // Unit normals; a degenerate face gets none and never makes a crease.
    let fu: Vec<Option<[f64; 3]>> = fw
        .par_iter()
        .map(|n| {
            let l = norm(*n);
            (l > 0.0).then(|| scale(*n, 1.0 / l))
        })
        .collect();
    // Vertex → incident faces (CSR).
    let mut start = vec![0usize; nv + 1];
    for f in &mesh.faces {
        for &i in f {
            start[i + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut inc = vec![0usize; start[nv]];
    for (fi, f) in mesh.faces.iter().enumerate() {
        for &i in f {
            inc[fill[i]] = fi;
            fill[i] += 1;
        }
    }
    let crease_vertex: Vec<bool> = (0..nv)
        .into_par_iter()
        .map(|v| {
            let fs = &inc[start[v]..start[v + 1]];
            fs.iter().enumerate().any(|(k, &a)| {
                fs[k + 1..].iter().any(|&b| match (fu[a], fu[b]) {
                    (Some(na), Some(nb)) => dot(na, nb) < cos_t,
                    _ => false,
                })
            })
        })
        .collect();
    let mut index = vec![u32::MAX; nf];
    let mut normals = Vec::new();
    for (fi, f) in mesh.faces.iter().enumerate() {
        if !f.iter().any(|&v| crease_vertex[v]) {
            continue;
        }
        let mut corners = [[0.0; 3]; 3];
        for (k, &v) in f.iter().enumerate() {
            let mut n = [0.0; 3];
            for &g in &inc[start[v]..start[v + 1]] {
                let smooth = match (fu[fi], fu[g]) {
                    (Some(a), Some(b)) => dot(a, b) >= cos_t,
                    _ => false,
                };
                if g == fi || smooth {
                    n = add(n, fw[g]);
                }
            }
            let l = norm(n);
            corners[k] = if l > 0.0 {
                scale(n, 1.0 / l)
            } else {
                fu[fi].unwrap_or([0.0; 3])
            };
        }
        index[fi] = normals.len() as u32;
        normals.push(corners);
    }
    (index, normals)
}

impl<'a> Renderer<'a> {
    /// Checks the mesh and colors and computes the vertex normals (kept sharp across edges whose
    /// dihedral angle exceeds [`CREASE_ANGLE`], see [`crease_normals`]).
    ///
    /// - `mesh` #V vertices, #F faces (at least one face; finite positions)
    /// - `colors` uniform, #V per-vertex or #F per-face colors
    pub fn new(mesh: &'a TriMesh, colors: Colors<'a>) -> Result<Self> {
        if mesh.faces.is_empty() {
            return Err(Error::invalid("cannot render a mesh without faces"));
        }
        let nv = mesh.n_vertices();
        if mesh.faces.iter().any(|f| f.iter().any(|&i| i >= nv)) {
            return Err(Error::invalid(
                "a face refers to a vertex that does not exist",
            ));
        }
        if mesh.vertices.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::invalid("mesh has non-finite vertex positions"));
        }
        match colors {
            Colors::PerVertex(c) if c.len() != nv => {
                return Err(Error::invalid(format!(
                    "{} vertex colors for a mesh of {nv} vertices",
                    c.len()
                )));
            }
            Colors::PerFace(c) if c.len() != mesh.n_faces() => {
                return Err(Error::invalid(format!(
                    "{} face colors for a mesh of {} faces",
                    c.len(),
                    mesh.n_faces()
                )));
            }
            _ => {}
        }
        // Frame what the faces use (unreferenced vertices would only shrink the picture).
        let mut is_used = vec![false; nv];
        for f in &mesh.faces {
            for &i in f {
                is_used[i] = true;
            }
        }
        let used: Option<Vec<[f64; 3]>> = (!is_used.iter().all(|&u| u)).then(|| {
            (0..nv)
                .filter(|&i| is_used[i])
                .map(|i| mesh.vertices[i])
                .collect()
        });
        let (corner_index, corner_normals) = crease_normals(mesh, CREASE_ANGLE);
        let pts = used.as_deref().unwrap_or(&mesh.vertices);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in pts {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Ok(Renderer {
            mesh,
            colors,
            normals: vertex_normals(mesh),
            bbox: (lo, hi),
            used,
            corner_index,
            corner_normals,
        })
    }

    /// The bounding box of the vertices that faces use.
    pub fn bbox(&self) -> ([f64; 3], [f64; 3]) {
        self.bbox
    }

    /// The camera [`Renderer::render`] uses for `view` at `width × height`: framed on the
    /// vertices that faces use ([`Camera::frame_points`]).
    pub fn camera(
        &self,
        view: View,
        opts: &RenderOptions,
        width: u32,
        height: u32,
    ) -> Result<Camera> {
        Camera::frame_points(
            self.used.as_deref().unwrap_or(&self.mesh.vertices),
            view,
            opts.up,
            opts.projection,
            width,
            height,
            opts.margin,
        )
    }

    /// Renders the mesh from `view` into a `width × height` image.
    pub fn render(&self, view: View, opts: &RenderOptions) -> Result<Image> {
        let s = opts.supersample.clamp(1, 8);
        let (w, h) = (opts.width, opts.height);
        let (sw, sh) = (w.checked_mul(s), h.checked_mul(s));
        let (Some(sw), Some(sh)) = (sw, sh) else {
            return Err(Error::usage("image size too large"));
        };
        if (sw as u64) * (sh as u64) > (1u64 << 28) {
            return Err(Error::resource(format!(
                "a {w}×{h} image at {s}× supersampling needs more than 2^28 samples"
            )));
        }
        let cam = self.camera(view, opts, sw, sh)?;
        let projected: Vec<[f64; 4]> = self
            .mesh
            .vertices
            .par_iter()
            .map(|&p| cam.project(p))
            .collect();
        let fixed: Vec<FixedVertex> = projected
            .par_iter()
            .map(|p| to_fixed([p[0], p[1], p[2]]))
            .collect();
        let vis = rasterize_fixed(&fixed, &self.mesh.faces, sw, sh);
        Ok(self.resolve(&vis, &cam, &projected, s, opts))
    }

    /// Shades the visible triangles of each pixel and averages its samples.
    fn resolve(
        &self,
        vis: &VisBuffer,
        cam: &Camera,
        projected: &[[f64; 4]],
        s: u32,
        opts: &RenderOptions,
    ) -> Image {
        let (w, h) = (opts.width as usize, opts.height as usize);
        let s = s as usize;
        let sw = vis.width as usize;
        let bg = match opts.background {
            Background::White => Some([255.0f32; 3]),
            Background::Color(c) => Some(c.map(|x| x as f32)),
            Background::Transparent => None,
        };
        let lights = Lights::new(cam);
        // Per-face colors and flat shading change abruptly between triangles: keep those exact.
        let continuous_ok =
            opts.shading == Shading::Smooth && !matches!(self.colors, Colors::PerFace(_));
        let mut pixels = vec![[0u8; 4]; w * h];
        pixels
            .par_chunks_mut(w.max(1))
            .enumerate()
            .for_each(|(y, row)| {
                let mut ids: Vec<(u32, u32, f64, f64)> = Vec::with_capacity(s * s);
                for (x, out) in row.iter_mut().enumerate() {
                    ids.clear();
                    let mut empty = 0u32;
                    // Fast path: one triangle covers the whole pixel — shade once at its centre.
                    let first = vis.face[y * s * sw + x * s];
                    let uniform = first != NO_FACE
                        && (0..s).all(|sy| {
                            vis.face[(y * s + sy) * sw + x * s..][..s]
                                .iter()
                                .all(|&f| f == first)
                        });
                    if uniform {
                        let n = (s * s) as f64;
                        let cx = (x * s) as f64 + s as f64 / 2.0;
                        let cy = (y * s) as f64 + s as f64 / 2.0;
                        ids.push((first, (s * s) as u32, cx * n, cy * n));
                    } else {
                        let (mut zmin, mut zmax) = (f32::INFINITY, f32::NEG_INFINITY);
                        for sy in 0..s {
                            for sx in 0..s {
                                let (px, py) = (x * s + sx, y * s + sy);
                                let f = vis.face[py * sw + px];
                                if f == NO_FACE {
                                    empty += 1;
                                    continue;
                                }
                                let z = vis.depth[py * sw + px];
                                zmin = zmin.min(z);
                                zmax = zmax.max(z);
                                let (cxs, cys) = (px as f64 + 0.5, py as f64 + 0.5);
                                match ids.iter_mut().find(|e| e.0 == f) {
                                    Some(e) => {
                                        e.1 += 1;
                                        e.2 += cxs;
                                        e.3 += cys;
                                    }
                                    None => ids.push((f, 1, cxs, cys)),
                                }
                            }
                        }
                        // Several small triangles of one continuous smooth surface (no
                        // background, no depth jump): they shade alike, so shade once, with the
                        // triangle under the pixel's central sample, at the pixel centre.
                        if empty == 0 && ids.len() > 1 && continuous_ok && zmax - zmin < DEPTH_JUMP
                        {
                            let (px, py) = (x * s + s / 2, y * s + s / 2);
                            let f = vis.face[py * sw + px];
                            let n = (s * s) as f64;
                            let cx = (x * s) as f64 + s as f64 / 2.0;
                            let cy = (y * s) as f64 + s as f64 / 2.0;
                            ids.clear();
                            ids.push((f, (s * s) as u32, cx * n, cy * n));
                        }
                    }
                    let total = (s * s) as f32;
                    let mut acc = [0.0f32; 3];
                    for &(f, k, sxs, sys) in &ids {
                        let c = self.shade(
                            f as usize,
                            [sxs / k as f64, sys / k as f64],
                            cam,
                            projected,
                            &lights,
                            opts.shading,
                        );
                        for ch in 0..3 {
                            acc[ch] += c[ch] * k as f32;
                        }
                    }
                    let covered = total - empty as f32;
                    *out = match bg {
                        Some(b) => {
                            let mut o = [0u8; 4];
                            for ch in 0..3 {
                                o[ch] = ((acc[ch] + b[ch] * empty as f32) / total)
                                    .round()
                                    .clamp(0.0, 255.0)
                                    as u8;
                            }
                            o[3] = 255;
                            o
                        }
                        None if covered > 0.0 => {
                            let mut o = [0u8; 4];
                            for ch in 0..3 {
                                o[ch] = (acc[ch] / covered).round().clamp(0.0, 255.0) as u8;
                            }
                            o[3] = (covered / total * 255.0).round() as u8;
                            o
                        }
                        None => [0, 0, 0, 0],
                    };
                }
            });
        Image {
            width: opts.width,
            height: opts.height,
            pixels,
        }
    }

    /// The lit color (0…255 per channel) of face `f` at sample position `p`.
    fn shade(
        &self,
        f: usize,
        p: [f64; 2],
        cam: &Camera,
        projected: &[[f64; 4]],
        lights: &Lights,
        shading: Shading,
    ) -> [f32; 3] {
        let vi = self.mesh.faces[f];
        let q = vi.map(|i| projected[i]);
        // Screen-space barycentrics at p, then perspective correction with the 1/distance weights.
        let edge = |a: [f64; 4], b: [f64; 4]| {
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        };
        let area =
            (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
        let mut l = if area != 0.0 {
            [
                edge(q[1], q[2]) / area,
                edge(q[2], q[0]) / area,
                edge(q[0], q[1]) / area,
            ]
        } else {
            [1.0 / 3.0; 3]
        };
        for x in l.iter_mut() {
            *x = x.max(0.0);
        }
        let mut mu = [l[0] * q[0][3], l[1] * q[1][3], l[2] * q[2][3]];
        let sum: f64 = mu.iter().sum();
        if sum > 0.0 {
            mu = mu.map(|m| m / sum);
        } else {
            mu = [1.0 / 3.0; 3];
        }
        let pos = vi.map(|i| self.mesh.vertices[i]);
        let view = match cam.projection {
            Projection::Orthographic => cam.back,
            Projection::Perspective { .. } => {
                let world =
                    [0, 1, 2].map(|k| mu[0] * pos[0][k] + mu[1] * pos[1][k] + mu[2] * pos[2][k]);
                cam.to_viewer(world)
            }
        };
        let fnrm = cross(sub(pos[1], pos[0]), sub(pos[2], pos[0]));
        let fl = norm(fnrm);
        let mut face_n = if fl > 0.0 {
            scale(fnrm, 1.0 / fl)
        } else {
            view
        };
        let mut sign = 1.0;
        if dot(face_n, view) < 0.0 {
            // Seen from its back side: two-sided lighting.
            sign = -1.0;
            face_n = scale(face_n, -1.0);
        }
        let n = match shading {
            Shading::Flat => face_n,
            Shading::Smooth => {
                let ci = self.corner_index[f];
                let nn = if ci == u32::MAX {
                    vi.map(|i| self.normals[i])
                } else {
                    self.corner_normals[ci as usize]
                };
                let s = [0, 1, 2]
                    .map(|k| sign * (mu[0] * nn[0][k] + mu[1] * nn[1][k] + mu[2] * nn[2][k]));
                let ls = norm(s);
                if ls > 1e-12 {
                    scale(s, 1.0 / ls)
                } else {
                    face_n
                }
            }
        };
        let base: [f32; 3] = match self.colors {
            Colors::Uniform(c) => c.map(|x| x as f32),
            Colors::PerFace(c) => c[f].map(|x| x as f32),
            Colors::PerVertex(c) => {
                let cc = vi.map(|i| c[i]);
                [0, 1, 2].map(|k| {
                    (mu[0] * cc[0][k] as f64 + mu[1] * cc[1][k] as f64 + mu[2] * cc[2][k] as f64)
                        as f32
                })
            }
        };
        lights.apply(base, n, view)
    }
}

/// The light rig, in world coordinates for one camera.
struct Lights {
    key: [f64; 3],
}

impl Lights {
    const AMBIENT: f64 = 0.28;
    const HEAD: f64 = 0.52;
    const KEY: f64 = 0.30;
    const SPECULAR: f64 = 0.16;
    const SHININESS: i32 = 32;

    fn new(cam: &Camera) -> Lights {
        // From the upper left, in front.
        let k = add(
            add(scale(cam.right, -0.45), scale(cam.up, 0.6)),
            scale(cam.back, 0.66),
        );
        Lights {
            key: scale(k, 1.0 / norm(k)),
        }
    }

    #[inline]
    fn apply(&self, base: [f32; 3], n: [f64; 3], view: [f64; 3]) -> [f32; 3] {
        let head = dot(n, view).max(0.0);
        let key = dot(n, self.key).max(0.0);
        let half = add(self.key, view);
        let hl = norm(half);
        let spec = if hl > 0.0 && key > 0.0 {
            dot(n, scale(half, 1.0 / hl)).max(0.0).powi(Self::SHININESS) * Self::SPECULAR
        } else {
            0.0
        };
        let diffuse = (Self::AMBIENT + Self::HEAD * head + Self::KEY * key) as f32;
        let spec = (spec * 255.0) as f32;
        base.map(|c| (c * diffuse + spec).min(255.0))
    }
}

/// Renders `mesh` with `colors` from `view` (see [`Renderer`]).
pub fn render(
    mesh: &TriMesh,
    colors: Colors<'_>,
    view: View,
    opts: &RenderOptions,
) -> Result<Image> {
    Renderer::new(mesh, colors)?.render(view, opts)
}
