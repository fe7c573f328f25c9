//! Byte-level helpers shared by the ASCII readers (OBJ, OFF, ASCII PLY, ASCII STL).
//!
//! The readers work on raw bytes, not `str`: a non-UTF-8 byte in a comment or in an ignored
//! statement is harmless, and one inside a number is reported as an invalid number on its line.

/// Lines of `data` with their 1-based numbers; `\n` separated, a trailing `\r` removed.
pub(crate) struct Lines<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Lines {
            data,
            pos: 0,
            line: 0,
        }
    }
    /// Like [`Lines::new`], numbering the first line `first_line`.
    pub(crate) fn starting_at(data: &'a [u8], first_line: usize) -> Self {
        Lines {
            data,
            pos: 0,
            line: first_line.saturating_sub(1),
        }
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a [u8]);
    fn next(&mut self) -> Option<Self::Item> {
        if self.pos >= self.data.len() {
            return None;
        }
        let rest = &self.data[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let mut line = &rest[..end];
        self.pos += end + 1;
        self.line += 1;
        if let Some((&b'\r', head)) = line.split_last() {
            line = head;
        }
        Some((self.line, line))
    }
}

/// Whitespace-separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// `line` up to (not including) the first `#`.
pub(crate) fn strip_comment(line: &[u8]) -> &[u8] {
    match line.iter().position(|&b| b == b'#') {
        Some(i) => &line[..i],
        None => line,
    }
}

/// A token parsed as a float (`None` if it is not a number or not UTF-8). Accepts what Rust's
/// `f64::from_str` accepts, including `nan` and `inf`: callers check finiteness themselves so
/// that the message can say "non-finite" rather than "invalid".
pub(crate) fn parse_f64(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

/// A token parsed as a signed integer (`None` if not an integer or out of `i64` range):
/// an optional sign and ASCII digits, nothing else (parsed by hand: no UTF-8 pass).
pub(crate) fn parse_i64(tok: &[u8]) -> Option<i64> {
    let (neg, digits) = match tok.first()? {
        b'-' => (true, &tok[1..]),
        b'+' => (false, &tok[1..]),
        _ => (false, tok),
    };
    if digits.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        // accumulate negatively so that i64::MIN parses
        v = v.checked_mul(10)?.checked_sub(d as i64)?;
    }
    if neg { Some(v) } else { v.checked_neg() }
}

/// A token for an error message: lossy UTF-8, at most 40 characters, quoted.
pub(crate) fn show(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(tok);
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    format!("'{}'", out.escape_debug())
}

/// Parses the three coordinates `toks` (the first three tokens) of a vertex; the error text
/// says which problem (missing, invalid, non-finite) without location.
pub(crate) fn parse_xyz<'a>(mut toks: impl Iterator<Item = &'a [u8]>) -> Result<[f64; 3], String> {
    let mut p = [0.0; 3];
    for (k, slot) in p.iter_mut().enumerate() {
        let Some(t) = toks.next() else {
            return Err(format!("vertex has {k} coordinates, needs 3"));
        };
        let x = parse_f64(t).ok_or_else(|| format!("invalid coordinate {}", show(t)))?;
        if !x.is_finite() {
            return Err(format!("non-finite coordinate {}", show(t)));
        }
        *slot = x;
    }
    Ok(p)
}

/// Appends the fan triangulation `(c0, ci, ci+1)` of polygon `poly` (≥ 3 corners) to `faces`.
pub(crate) fn fan(poly: &[usize], faces: &mut Vec<[usize; 3]>) {
    for i in 1..poly.len().saturating_sub(1) {
        faces.push([poly[0], poly[i], poly[i + 1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_strip_cr_and_number() {
        let v: Vec<_> = Lines::new(b"a\r\nb\n\nc").collect();
        assert_eq!(
            v,
            vec![
                (1, &b"a"[..]),
                (2, &b"b"[..]),
                (3, &b""[..]),
                (4, &b"c"[..])
            ]
        );
    }

    #[test]
    fn xyz_errors() {
        assert_eq!(parse_xyz(tokens(b"1 2 3 4")), Ok([1.0, 2.0, 3.0]));
        assert!(
            parse_xyz(tokens(b"1 2"))
                .unwrap_err()
                .contains("2 coordinates")
        );
        assert!(
            parse_xyz(tokens(b"1 nan 2"))
                .unwrap_err()
                .contains("non-finite")
        );
        assert!(parse_xyz(tokens(b"1 x 2")).unwrap_err().contains("invalid"));
        assert!(
            parse_xyz(tokens(b"1 \xff 2"))
                .unwrap_err()
                .contains("invalid")
        );
    }

    #[test]
    fn integers() {
        for (t, v) in [
            (&b"0"[..], Some(0)),
            (b"-12", Some(-12)),
            (b"+7", Some(7)),
            (b"9223372036854775807", Some(i64::MAX)),
            (b"-9223372036854775808", Some(i64::MIN)),
            (b"9223372036854775808", None),
            (b"-", None),
            (b"", None),
            (b"1.0", None),
            (b"1e3", None),
            (b"\xff", None),
        ] {
            assert_eq!(parse_i64(t), v, "{}", show(t));
        }
    }

    #[test]
    fn fan_triangulation() {
        let mut f = Vec::new();
        fan(&[0, 1, 2, 3, 4], &mut f);
        assert_eq!(f, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    }
}
