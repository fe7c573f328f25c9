//! NumPy `.npy` files: f64 little-endian C-order writing; reading f64/f32/integer/bool arrays in
//! C or Fortran order (returned as f64 in C order). Hand-written: the format is a magic string,
//! a version, a Python-dict header and raw data.

use super::atomic::write_atomic;
use crate::error::{Error, Result};
use std::path::Path;

const MAGIC: &[u8] = b"\x93NUMPY";

fn header(shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_s = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_s}, }}");
    // Pad with spaces so that magic + version + length + dict + '\n' is a multiple of 64.
    let unpadded = MAGIC.len() + 2 + 2 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut h = Vec::with_capacity(10 + dict.len());
    h.extend_from_slice(MAGIC);
    h.extend_from_slice(&[1, 0]);
    h.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h
}

fn write_array(path: &Path, shape: &[usize], data: &[f64]) -> Result<()> {
    let h = header(shape);
    write_atomic(path, |w| {
        w.write_all(&h)?;
        let mut buf = Vec::with_capacity(8 * data.len().min(1 << 16));
        for chunk in data.chunks(1 << 16) {
            buf.clear();
            for x in chunk {
                buf.extend_from_slice(&x.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        Ok(())
    })
}

/// Writes a 1-D f64 array (`values` #n) as `.npy` (shape `(n,)`).
pub fn write_npy_1d(path: &Path, values: &[f64]) -> Result<()> {
    write_array(path, &[values.len()], values)
}

/// Writes a `rows` by `cols` f64 matrix given in row-major order (`data` #rows·#cols) as `.npy`
/// (C order, shape `(rows, cols)`).
pub fn write_npy_2d(path: &Path, rows: usize, cols: usize, data: &[f64]) -> Result<()> {
    if rows.checked_mul(cols) != Some(data.len()) {
        return Err(Error::other(format!(
            "{}: {} values for a {rows} × {cols} array",
            path.display(),
            data.len()
        )));
    }
    write_array(path, &[rows, cols], data)
}

/// Element types we read.
#[derive(Clone, Copy, Debug)]
enum Dtype {
    F8,
    F4,
    I(usize),
    U(usize),
    Bool,
}

/// Reads a `.npy` file: `(shape, values)` with the values as f64 in C (row-major) order.
/// Accepts f8/f4, signed/unsigned integers of 1–8 bytes and bool, either byte order, C or
/// Fortran order, format versions 1–3. The data size is checked against the file size.
pub fn read_npy(path: &Path) -> Result<(Vec<usize>, Vec<f64>)> {
    let data = super::read_file(path)?;
    parse_npy(&data).map_err(|e| Error::input(path, e))
}

/// Reads a 2-D `.npy` file (any dtype and order [`read_npy`] accepts) as a matrix.
///
/// - returns #rows by #cols, the array's `shape`; a file of another dimension is an error
///   naming the file
pub fn read_npy_matrix(path: &Path) -> Result<crate::linalg::Mat<f64>> {
    let (shape, v) = read_npy(path)?;
    match shape[..] {
        [rows, cols] => Ok(crate::linalg::Mat::from_fn(rows, cols, |i, j| {
            v[i * cols + j]
        })),
        _ => Err(Error::input(
            path,
            format!("expected a 2-D array, the file holds shape {shape:?}"),
        )),
    }
}

/// [`read_npy`] on bytes in memory.
pub fn parse_npy(data: &[u8]) -> std::result::Result<(Vec<usize>, Vec<f64>), String> {
    if !data.starts_with(MAGIC) {
        return Err("not a .npy file (no \\x93NUMPY magic)".into());
    }
    let major = *data.get(6).ok_or("truncated .npy header")?;
    let (len, start) = match major {
        1 => {
            let b = data.get(8..10).ok_or("truncated .npy header")?;
            (u16::from_le_bytes([b[0], b[1]]) as usize, 10usize)
        }
        2 | 3 => {
            let b = data.get(8..12).ok_or("truncated .npy header")?;
            (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
        }
        v => return Err(format!("unsupported .npy format version {v}")),
    };
    let dict = data
        .get(start..start.saturating_add(len))
        .ok_or("truncated .npy header")?;
    let dict = std::str::from_utf8(dict).map_err(|_| "npy header is not text")?;
    let descr = dict_value(dict, "descr").ok_or("npy header has no 'descr'")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|s| s.split('\'').next())
        .ok_or_else(|| format!("unsupported npy descr {descr}"))?;
    let fortran = match dict_value(dict, "fortran_order") {
        Some(v) if v.starts_with("True") => true,
        Some(v) if v.starts_with("False") => false,
        _ => return Err("npy header has no valid 'fortran_order'".into()),
    };
    let shape_s = dict_value(dict, "shape").ok_or("npy header has no 'shape'")?;
    let inner = shape_s
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or("npy shape is not a tuple")?;
    let mut shape = Vec::new();
    for d in inner.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        shape.push(
            d.parse::<usize>()
                .map_err(|_| format!("invalid npy dimension '{d}'"))?,
        );
    }
    // split after the first byte only where that is a character boundary (a non-ASCII first
    // character is no byte-order mark: unsupported, not a panic; found by fuzzing)
    let Some((order, code)) = descr.split_at_checked(descr.len().min(1)) else {
        return Err(format!("unsupported npy descr '{descr}'"));
    };
    let big = match order {
        "<" | "|" | "=" => false,
        ">" => true,
        _ => return Err(format!("unsupported npy descr '{descr}'")),
    };
    let dtype = match code {
        "f8" => Dtype::F8,
        "f4" => Dtype::F4,
        "b1" | "?" => Dtype::Bool,
        c if c.len() == 2 && matches!(c.get(1..), Some("1" | "2" | "4" | "8")) => {
            let size = c[1..].parse::<usize>().unwrap_or(8);
            match &c[..1] {
                "i" => Dtype::I(size),
                "u" => Dtype::U(size),
                _ => return Err(format!("unsupported npy dtype '{descr}'")),
            }
        }
        _ => return Err(format!("unsupported npy dtype '{descr}'")),
    };
    let size = match dtype {
        Dtype::F8 => 8,
        Dtype::F4 => 4,
        Dtype::I(s) | Dtype::U(s) => s,
        Dtype::Bool => 1,
    };
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or("npy shape overflows")?;
    let body = &data[(start + len).min(data.len())..];
    let bytes = count.checked_mul(size).ok_or("npy shape overflows")?;
    if body.len() < bytes {
        return Err(format!(
            "npy shape {shape:?} needs {bytes} bytes of data but the file has {} (truncated?)",
            body.len()
        ));
    }
    let mut vals = Vec::with_capacity(count);
    for chunk in body[..bytes].chunks_exact(size) {
        let mut b = [0u8; 8];
        b[..size].copy_from_slice(chunk);
        if big {
            b[..size].reverse();
        }
        vals.push(match dtype {
            Dtype::F8 => f64::from_le_bytes(b),
            Dtype::F4 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Dtype::Bool => (b[0] != 0) as u8 as f64,
            Dtype::U(_) => u64::from_le_bytes(b) as f64,
            Dtype::I(s) => {
                // sign-extend from s bytes
                let shift = 64 - 8 * s as u32;
                ((u64::from_le_bytes(b) << shift) as i64 >> shift) as f64
            }
        });
    }
    if fortran && shape.len() > 1 {
        vals = fortran_to_c(&shape, &vals);
    }
    Ok((shape, vals))
}

/// The text after `'key':` in a npy header dict.
fn dict_value<'a>(dict: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("'{key}'");
    let i = dict.find(&pat)? + pat.len();
    let rest = dict[i..].trim_start().strip_prefix(':')?;
    Some(rest.trim_start())
}

/// Reorders column-major (Fortran) values of `shape` into row-major (C) order.
fn fortran_to_c(shape: &[usize], vals: &[f64]) -> Vec<f64> {
    let nd = shape.len();
    // Fortran strides: stride[0] = 1, stride[k] = stride[k-1]·shape[k-1].
    let mut fstride = vec![1usize; nd];
    for k in 1..nd {
        fstride[k] = fstride[k - 1] * shape[k - 1];
    }
    let mut out = Vec::with_capacity(vals.len());
    let mut idx = vec![0usize; nd];
    for _ in 0..vals.len() {
        let off: usize = idx.iter().zip(&fstride).map(|(i, s)| i * s).sum();
        out.push(vals[off]);
        // increment the C-order multi-index (last axis fastest)
        for k in (0..nd).rev() {
            idx[k] += 1;
            if idx[k] < shape[k] {
                break;
            }
            idx[k] = 0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned() {
        for shape in [&[5usize][..], &[3, 4], &[123456, 322]] {
            let h = header(shape);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
        }
    }

    #[test]
    fn fortran_order_is_transposed() {
        // 2×3 matrix [[0,1,2],[3,4,5]] stored column-major: 0,3,1,4,2,5
        let c = fortran_to_c(&[2, 3], &[0.0, 3.0, 1.0, 4.0, 2.0, 5.0]);
        assert_eq!(c, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn garbage_is_an_error() {
        for bytes in [
            &b""[..],
            b"\x93NUMPY",
            b"\x93NUMPY\x01\x00\xff\xff{",
            b"\x93NUMPY\x01\x00\x10\x00{'descr': '<f8',",
        ] {
            assert!(parse_npy(bytes).is_err());
        }
        let mut h = header(&[1 << 40]);
        h.extend_from_slice(&[0; 16]);
        assert!(parse_npy(&h).unwrap_err().contains("truncated"));
    }

    /// Inputs the npy fuzz target found: an error, not a panic.
    #[test]
    fn fuzz_findings_are_errors() {
        for (bytes, piece) in crate::testdata::corpus::npy_found_by_fuzzing() {
            let e = parse_npy(&bytes).unwrap_err();
            assert!(e.contains(piece), "{e}");
        }
    }
}
