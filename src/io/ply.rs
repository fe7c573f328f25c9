//! Stanford PLY: reader (ASCII, binary little and big endian) and binary writer.
//!
//! Reader: own parser rather than `ply-rs-bw`, which builds a `LinkedHashMap<String, Property>`
//! per vertex and per face (one heap map per element: several allocations per record on a
//! 345k-face file) and gives no byte offsets or counts-versus-size checks; this one reads the
//! header, checks every element count against the bytes that follow it before allocating
//! anything, and then reads records straight into [`TriMesh`].
//!
//! - vertex `x`, `y`, `z` may have any scalar type (`char` … `double`, also `int8` … `float64`);
//! - faces come from element `face` with a list property `vertex_indices` or `vertex_index`
//!   (any integer count and index type), fan-triangulated; element `tristrips` (a strip with
//!   `-1` restarts, as in the original Igea scan) is unrolled with alternating winding;
//! - every other property and element is skipped (in binary, by its exact byte size).

use super::atomic::write_atomic;
use super::text::{Lines, fan, parse_f64, parse_i64, show, tokens};
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use std::path::Path;

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Bytes per record if every property is a scalar (binary fixed stride).
    fn fixed_stride(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => Some(s.size()),
                Kind::List { .. } => None,
            })
            .sum()
    }
    /// The fewest bytes one record can take.
    fn min_record_bytes(&self, enc: Encoding) -> u64 {
        self.props
            .iter()
            .map(|p| match (enc, &p.kind) {
                (Encoding::Ascii, _) => 2, // a digit and a separator
                (_, Kind::Scalar(s)) => s.size() as u64,
                (_, Kind::List { count, .. }) => count.size() as u64,
            })
            .sum()
    }
    fn prop(&self, name: &str) -> Option<usize> {
        self.props.iter().position(|p| p.name == name)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body: usize,
    /// Line number of the body's first line (ASCII).
    body_line: usize,
}

/// The header may hold long comment blocks, but never more than this.
const MAX_HEADER_BYTES: usize = 1 << 20;

fn parse_header(data: &[u8]) -> std::result::Result<Header, String> {
    if !data.starts_with(b"ply\n") && !data.starts_with(b"ply\r\n") {
        return Err("not a PLY file (does not start with 'ply')".into());
    }
    let scan = &data[..data.len().min(MAX_HEADER_BYTES)];
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut consumed = 0usize;
    for (ln, line) in Lines::new(scan) {
        // Position after this line's '\n' (Lines strips '\n' and a trailing '\r').
        let raw_len = scan[consumed..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(scan.len() - consumed, |p| p + 1);
        consumed += raw_len;
        if ln == 1 {
            continue; // "ply"
        }
        let t: Vec<&[u8]> = tokens(line).collect();
        match t.first().copied() {
            None => continue,
            Some(b"comment") | Some(b"obj_info") => continue,
            Some(b"format") => {
                encoding = Some(match t.get(1).copied() {
                    Some(b"ascii") => Encoding::Ascii,
                    Some(b"binary_little_endian") => Encoding::BinaryLe,
                    Some(b"binary_big_endian") => Encoding::BinaryBe,
                    other => {
                        return Err(format!(
                            "header line {ln}: unknown format {}",
                            show(other.unwrap_or_default())
                        ));
                    }
                });
            }
            Some(b"element") => {
                let (Some(name), Some(count)) = (t.get(1), t.get(2)) else {
                    return Err(format!(
                        "header line {ln}: 'element' needs a name and a count"
                    ));
                };
                let count = match parse_i64(count) {
                    Some(c) if c >= 0 => c as u64,
                    _ => {
                        return Err(format!(
                            "header line {ln}: invalid element count {}",
                            show(count)
                        ));
                    }
                };
                let name = String::from_utf8_lossy(name).into_owned();
                if elements.iter().any(|e| e.name == name) {
                    return Err(format!("header line {ln}: element '{name}' declared twice"));
                }
                elements.push(Element {
                    name,
                    count,
                    props: Vec::new(),
                });
            }
            Some(b"property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(format!("header line {ln}: property before any element"));
                };
                let ty = |k: usize| -> std::result::Result<Scalar, String> {
                    let tok = t.get(k).copied().unwrap_or_default();
                    Scalar::from_name(tok).ok_or_else(|| {
                        format!("header line {ln}: unknown property type {}", show(tok))
                    })
                };
                let (kind, name) = if t.get(1).copied() == Some(b"list") {
                    let count = ty(2)?;
                    if !count.is_int() {
                        return Err(format!(
                            "header line {ln}: list count type must be an integer type"
                        ));
                    }
                    (
                        Kind::List {
                            count,
                            item: ty(3)?,
                        },
                        t.get(4),
                    )
                } else {
                    (Kind::Scalar(ty(1)?), t.get(2))
                };
                let Some(name) = name else {
                    return Err(format!("header line {ln}: property without a name"));
                };
                el.props.push(Property {
                    name: String::from_utf8_lossy(name).into_owned(),
                    kind,
                });
            }
            Some(b"end_header") => {
                let encoding = encoding.ok_or("header has no 'format' line")?;
                return Ok(Header {
                    encoding,
                    elements,
                    body: consumed,
                    body_line: ln + 1,
                });
            }
            Some(other) => {
                return Err(format!("header line {ln}: unknown keyword {}", show(other)));
            }
        }
    }
    if data.len() > MAX_HEADER_BYTES {
        Err("no 'end_header' in the first 1 MiB".into())
    } else {
        Err("header has no 'end_header' line (truncated?)".into())
    }
}

/// A reader of values from the body, ASCII or binary.
trait Source {
    fn float(&mut self, ty: Scalar) -> std::result::Result<f64, String>;
    fn int(&mut self, ty: Scalar) -> std::result::Result<i64, String>;
    fn skip(&mut self, ty: Scalar) -> std::result::Result<(), String>;
    /// Skips `n` records of fixed `stride` bytes (binary only; ASCII returns false).
    fn skip_fixed(&mut self, _n: u64, _stride: usize) -> std::result::Result<bool, String> {
        Ok(false)
    }
    /// Location prefix for messages ("line 12, " in ASCII, "" in binary).
    fn at(&self) -> String;
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    big: bool,
}

const TRUNCATED: &str = "unexpected end of file (truncated?)";

impl Binary<'_> {
    #[inline]
    fn take<const N: usize>(&mut self) -> std::result::Result<[u8; N], String> {
        let end = self.pos.checked_add(N).filter(|&e| e <= self.data.len());
        let Some(end) = end else {
            return Err(TRUNCATED.into());
        };
        let mut b = [0u8; N];
        b.copy_from_slice(&self.data[self.pos..end]);
        self.pos = end;
        if self.big {
            b.reverse();
        }
        Ok(b)
    }
}

impl Source for Binary<'_> {
    #[inline]
    fn float(&mut self, ty: Scalar) -> std::result::Result<f64, String> {
        Ok(match ty {
            Scalar::F32 => f32::from_le_bytes(self.take()?) as f64,
            Scalar::F64 => f64::from_le_bytes(self.take()?),
            _ => self.int(ty)? as f64,
        })
    }
    #[inline]
    fn int(&mut self, ty: Scalar) -> std::result::Result<i64, String> {
        Ok(match ty {
            Scalar::I8 => i8::from_le_bytes(self.take()?) as i64,
            Scalar::U8 => u8::from_le_bytes(self.take()?) as i64,
            Scalar::I16 => i16::from_le_bytes(self.take()?) as i64,
            Scalar::U16 => u16::from_le_bytes(self.take()?) as i64,
            Scalar::I32 => i32::from_le_bytes(self.take()?) as i64,
            Scalar::U32 => u32::from_le_bytes(self.take()?) as i64,
            Scalar::F32 | Scalar::F64 => return Err("float where an integer is needed".into()),
        })
    }
    #[inline]
    fn skip(&mut self, ty: Scalar) -> std::result::Result<(), String> {
        self.skip_fixed(1, ty.size()).map(|_| ())
    }
    fn skip_fixed(&mut self, n: u64, stride: usize) -> std::result::Result<bool, String> {
        let bytes = n.checked_mul(stride as u64).ok_or(TRUNCATED)?;
        if bytes > (self.data.len() - self.pos) as u64 {
            return Err(TRUNCATED.into());
        }
        self.pos += bytes as usize;
        Ok(true)
    }
    fn at(&self) -> String {
        String::new()
    }
}

struct Ascii<'a> {
    lines: Lines<'a>,
    line: &'a [u8],
    ln: usize,
}

impl<'a> Ascii<'a> {
    fn token(&mut self) -> std::result::Result<&'a [u8], String> {
        loop {
            let start = self.line.iter().position(|b| !b.is_ascii_whitespace());
            if let Some(s) = start {
                let rest = &self.line[s..];
                let len = rest
                    .iter()
                    .position(|b| b.is_ascii_whitespace())
                    .unwrap_or(rest.len());
                self.line = &rest[len..];
                return Ok(&rest[..len]);
            }
            match self.lines.next() {
                Some((ln, l)) => {
                    self.ln = ln;
                    self.line = l;
                }
                None => return Err("unexpected end of file (truncated?)".into()),
            }
        }
    }
}

impl Source for Ascii<'_> {
    fn float(&mut self, _ty: Scalar) -> std::result::Result<f64, String> {
        let t = self.token()?;
        parse_f64(t).ok_or_else(|| format!("invalid number {}", show(t)))
    }
    fn int(&mut self, _ty: Scalar) -> std::result::Result<i64, String> {
        let t = self.token()?;
        parse_i64(t).ok_or_else(|| format!("invalid integer {}", show(t)))
    }
    fn skip(&mut self, _ty: Scalar) -> std::result::Result<(), String> {
        self.token().map(|_| ())
    }
    fn at(&self) -> String {
        format!("line {}, ", self.ln)
    }
}

/// Everything read from a PLY file: the mesh and every other scalar vertex/face property.
#[derive(Clone, Debug, Default)]
pub struct PlyContents {
    pub mesh: TriMesh,
    /// Scalar vertex properties other than x, y, z, in header order: (name, #V values).
    pub vertex_props: Vec<(String, Vec<f64>)>,
    /// Scalar face properties, in header order: (name, one value per input polygon).
    pub face_props: Vec<(String, Vec<f64>)>,
}

/// The vertex count a PLY header declares (`None` if the header cannot be read).
pub(crate) fn declared_vertices(data: &[u8]) -> Option<u64> {
    let h = parse_header(data).ok()?;
    h.elements
        .iter()
        .find(|e| e.name == "vertex")
        .map(|e| e.count)
}

/// Parses PLY `data`; errors are one-line problems (the caller adds the file name).
pub(crate) fn parse(data: &[u8], keep_props: bool) -> std::result::Result<PlyContents, String> {
    let h = parse_header(data)?;
    let body = &data[h.body..];
    let lay = layout(&h)?;
    // Counts against size, before any allocation.
    let need = h.elements.iter().fold(0u64, |acc, el| {
        acc.saturating_add(el.count.saturating_mul(el.min_record_bytes(h.encoding)))
    });
    if need > body.len() as u64 + 1 {
        let counts: Vec<String> = h
            .elements
            .iter()
            .map(|el| format!("{} '{}'", el.count, el.name))
            .collect();
        return Err(format!(
            "header claims {} elements (at least {need} bytes) but only {} bytes follow the \
             header (truncated or corrupt)",
            counts.join(", "),
            body.len()
        ));
    }
    match h.encoding {
        Encoding::Ascii => {
            let mut src = Ascii {
                lines: Lines::starting_at(body, h.body_line),
                line: b"",
                ln: h.body_line,
            };
            read_body(&h, &lay, &mut src, keep_props)
        }
        enc => {
            let mut src = Binary {
                data: body,
                pos: 0,
                big: enc == Encoding::BinaryBe,
            };
            read_body(&h, &lay, &mut src, keep_props)
        }
    }
}

/// Where the mesh is in the elements: the x/y/z property positions of `vertex`, the vertex
/// count, and per element the position of its index list (faces and strips).
struct Layout {
    xyz: [usize; 3],
    nv: usize,
    index_list: Vec<Option<usize>>,
}

/// Checks that the header describes a mesh we can read, before looking at the body.
fn layout(h: &Header) -> std::result::Result<Layout, String> {
    let vel = h
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or("no 'vertex' element")?;
    if vel.count == 0 {
        return Err("no vertices (element vertex 0)".into());
    }
    let mut xyz = [0usize; 3];
    for (k, c) in ["x", "y", "z"].into_iter().enumerate() {
        let i = vel
            .prop(c)
            .ok_or_else(|| format!("vertex element has no '{c}' property"))?;
        if !matches!(vel.props[i].kind, Kind::Scalar(_)) {
            return Err(format!("vertex property '{c}' is a list"));
        }
        xyz[k] = i;
    }
    let mut index_list = Vec::with_capacity(h.elements.len());
    for el in &h.elements {
        index_list.push(match el.name.as_str() {
            "face" | "tristrips" => {
                let i = el
                    .prop("vertex_indices")
                    .or_else(|| el.prop("vertex_index"))
                    .ok_or_else(|| format!("'{}' element has no 'vertex_indices' list", el.name))?;
                match el.props[i].kind {
                    Kind::List { item, .. } if item.is_int() => Some(i),
                    Kind::List { .. } => {
                        return Err(format!("'{}' indices are not of an integer type", el.name));
                    }
                    Kind::Scalar(_) => {
                        return Err(format!("'{}' vertex_indices is not a list", el.name));
                    }
                }
            }
            _ => None,
        });
    }
    Ok(Layout {
        xyz,
        // ≤ the file size: checked against it before the body is read
        nv: vel.count as usize,
        index_list,
    })
}

fn read_body<S: Source>(
    h: &Header,
    lay: &Layout,
    src: &mut S,
    keep_props: bool,
) -> std::result::Result<PlyContents, String> {
    let (xyz, nv) = (lay.xyz, lay.nv);
    let mut out = PlyContents::default();
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[usize; 3]> = Vec::new();
    let mut poly: Vec<usize> = Vec::with_capacity(16);
    for (ei, el) in h.elements.iter().enumerate() {
        let count = el.count as usize;
        let is_vertex = el.name == "vertex";
        let index_list = lay.index_list[ei];
        if el.props.is_empty() {
            continue; // records of no bytes: nothing to read, however many are declared
        }
        if !is_vertex && index_list.is_none() {
            if let Some(stride) = el.fixed_stride() {
                if src
                    .skip_fixed(el.count, stride)
                    .map_err(|e| format!("in element '{}': {e}", el.name))?
                {
                    continue;
                }
            }
        }
        // Scalar properties kept as columns.
        let keep: Vec<Option<usize>> = el
            .props
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let wanted = keep_props
                    && matches!(p.kind, Kind::Scalar(_))
                    && (is_vertex && !xyz.contains(&i) || el.name == "face");
                wanted.then_some(i)
            })
            .collect();
        let mut cols: Vec<(String, Vec<f64>)> = keep
            .iter()
            .flatten()
            .map(|&i| (el.props[i].name.clone(), Vec::with_capacity(count)))
            .collect();
        if is_vertex {
            vertices.reserve_exact(count);
        } else if index_list.is_some() {
            faces.reserve(count);
        }
        for r in 0..count {
            let mut p = [0.0f64; 3];
            let mut col = 0;
            for (i, prop) in el.props.iter().enumerate() {
                let ctx = |src: &S, e: String| {
                    format!("{}{} {} of {}: {e}", src.at(), el.name, r, el.count)
                };
                match prop.kind {
                    Kind::Scalar(ty) => {
                        if is_vertex && xyz.contains(&i) {
                            let k = xyz.iter().position(|&j| j == i).unwrap_or(0);
                            p[k] = src.float(ty).map_err(|e| ctx(src, e))?;
                        } else if keep[i].is_some() {
                            let x = src.float(ty).map_err(|e| ctx(src, e))?;
                            cols[col].1.push(x);
                            col += 1;
                        } else {
                            src.skip(ty).map_err(|e| ctx(src, e))?;
                        }
                    }
                    Kind::List { count: ct, item } => {
                        let n = src.int(ct).map_err(|e| ctx(src, e))?;
                        if n < 0 {
                            return Err(ctx(src, format!("negative list length {n}")));
                        }
                        if index_list == Some(i) {
                            poly.clear();
                            for _ in 0..n {
                                let j = src.int(item).map_err(|e| ctx(src, e))?;
                                let strip_restart = el.name == "tristrips" && j == -1;
                                if !strip_restart && (j < 0 || j as u64 >= nv as u64) {
                                    return Err(ctx(
                                        src,
                                        format!("vertex index {j} out of range ({nv} vertices)"),
                                    ));
                                }
                                poly.push(if strip_restart {
                                    usize::MAX
                                } else {
                                    j as usize
                                });
                            }
                            if el.name == "tristrips" {
                                unroll_strip(&poly, &mut faces);
                            } else if poly.len() < 3 {
                                return Err(ctx(
                                    src,
                                    format!("face with {n} vertices (needs at least 3)"),
                                ));
                            } else {
                                fan(&poly, &mut faces);
                            }
                        } else {
                            for _ in 0..n {
                                src.skip(item).map_err(|e| ctx(src, e))?;
                            }
                        }
                    }
                }
            }
            if is_vertex {
                if !p.iter().all(|x| x.is_finite()) {
                    return Err(format!(
                        "{}vertex {r}: non-finite coordinate ({}, {}, {})",
                        src.at(),
                        p[0],
                        p[1],
                        p[2]
                    ));
                }
                vertices.push(p);
            }
        }
        if is_vertex {
            out.vertex_props = cols;
        } else if el.name == "face" {
            out.face_props = cols;
        }
    }
    out.mesh = TriMesh::new(vertices, faces);
    Ok(out)
}

/// Unrolls a triangle strip (`usize::MAX` = restart) with alternating winding.
fn unroll_strip(strip: &[usize], faces: &mut Vec<[usize; 3]>) {
    for run in strip.split(|&j| j == usize::MAX) {
        for i in 2..run.len() {
            if i % 2 == 0 {
                faces.push([run[i - 2], run[i - 1], run[i]]);
            } else {
                faces.push([run[i - 1], run[i - 2], run[i]]);
            }
        }
    }
}

/// Reads every scalar vertex and face property of a PLY file (for example `quality` as
/// written by [`write_ply`]) together with the mesh.
pub fn read_ply_contents(path: &Path) -> Result<PlyContents> {
    let data = super::read_file(path)?;
    parse(&data, true).map_err(|e| Error::input(path, e))
}

/// What to write besides the mesh; see [`write_ply_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct PlyOptions<'a> {
    /// #V RGB vertex colors (`uchar red green blue`).
    pub vertex_colors: Option<&'a [[u8; 3]]>,
    /// Named per-vertex values, each #V long, written as `float` properties. MeshLab shows a
    /// property called `quality` as vertex quality.
    pub vertex_props: &'a [(&'a str, &'a [f64])],
    /// #F RGB face colors (`uchar red green blue` on the face element), e.g. segment labels.
    pub face_colors: Option<&'a [[u8; 3]]>,
    /// Write x, y, z as `double` instead of `float`.
    pub double_positions: bool,
}

/// Writes `mesh` as binary little-endian PLY with vertex colors and float vertex properties.
///
/// - `mesh`    #V vertices, #F faces
/// - `colors`  optional #V RGB colors
/// - `props`   named #V value arrays, written as `float` (e.g. `("quality", &saliency)`)
///
/// Positions are written as `float` (f32): every viewer reads it (MeshLab, Blender,
/// CloudCompare, three.js) and it halves the size; exact values belong in the `.npy` outputs.
/// Use [`write_ply_with`] with `double_positions` for a bit-exact copy of the positions.
pub fn write_ply(
    path: &Path,
    mesh: &TriMesh,
    colors: Option<&[[u8; 3]]>,
    props: &[(&str, &[f64])],
) -> Result<()> {
    write_ply_with(
        path,
        mesh,
        &PlyOptions {
            vertex_colors: colors,
            vertex_props: props,
            ..Default::default()
        },
    )
}

/// Writes `mesh` with one RGB color per face (`face_colors` #F), e.g. a segmentation.
pub fn write_ply_face_colors(path: &Path, mesh: &TriMesh, face_colors: &[[u8; 3]]) -> Result<()> {
    write_ply_with(
        path,
        mesh,
        &PlyOptions {
            face_colors: Some(face_colors),
            ..Default::default()
        },
    )
}

/// Writes `mesh` as binary little-endian PLY with everything `opts` asks for. Array lengths
/// and property names are checked first (an error, nothing written).
pub fn write_ply_with(path: &Path, mesh: &TriMesh, opts: &PlyOptions) -> Result<()> {
    let (nv, nf) = (mesh.n_vertices(), mesh.n_faces());
    let bad = |m: String| Err(Error::other(format!("{}: {m}", path.display())));
    if let Some(c) = opts.vertex_colors {
        if c.len() != nv {
            return bad(format!("{} vertex colors for {nv} vertices", c.len()));
        }
    }
    if let Some(c) = opts.face_colors {
        if c.len() != nf {
            return bad(format!("{} face colors for {nf} faces", c.len()));
        }
    }
    let reserved = ["x", "y", "z", "red", "green", "blue"];
    for (k, (name, vals)) in opts.vertex_props.iter().enumerate() {
        if vals.len() != nv {
            return bad(format!(
                "property '{name}' has {} values for {nv} vertices",
                vals.len()
            ));
        }
        let valid = !name.is_empty() && name.bytes().all(|b| b.is_ascii_graphic());
        let taken = reserved.contains(name) || opts.vertex_props[..k].iter().any(|p| p.0 == *name);
        if !valid || taken {
            return bad(format!("invalid or repeated property name '{name}'"));
        }
    }
    if nv > i32::MAX as usize {
        return bad(format!("{nv} vertices do not fit PLY int indices"));
    }
    let mut head = String::from("ply\nformat binary_little_endian 1.0\ncomment meshsal\n");
    head += &format!("element vertex {nv}\n");
    let pt = if opts.double_positions {
        "double"
    } else {
        "float"
    };
    for c in ["x", "y", "z"] {
        head += &format!("property {pt} {c}\n");
    }
    if opts.vertex_colors.is_some() {
        head += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    for (name, _) in opts.vertex_props {
        head += &format!("property float {name}\n");
    }
    head += &format!("element face {nf}\nproperty list uchar int vertex_indices\n");
    if opts.face_colors.is_some() {
        head += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    head += "end_header\n";
    write_atomic(path, |w| {
        w.write_all(head.as_bytes())?;
        let mut rec = Vec::with_capacity(64);
        for (i, v) in mesh.vertices.iter().enumerate() {
            rec.clear();
            for x in v {
                if opts.double_positions {
                    rec.extend_from_slice(&x.to_le_bytes());
                } else {
                    rec.extend_from_slice(&(*x as f32).to_le_bytes());
                }
            }
            if let Some(c) = opts.vertex_colors {
                rec.extend_from_slice(&c[i]);
            }
            for (_, vals) in opts.vertex_props {
                rec.extend_from_slice(&(vals[i] as f32).to_le_bytes());
            }
            w.write_all(&rec)?;
        }
        for (i, f) in mesh.faces.iter().enumerate() {
            rec.clear();
            rec.push(3);
            for &j in f {
                rec.extend_from_slice(&(j as i32).to_le_bytes());
            }
            if let Some(c) = opts.face_colors {
                rec.extend_from_slice(&c[i]);
            }
            w.write_all(&rec)?;
        }
        Ok(())
    })
}
