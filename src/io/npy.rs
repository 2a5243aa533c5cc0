//! Minimal reader and writer for NumPy `.npy` files (format versions 1.0–3.0) holding
//! little-endian `float64` or `float32` arrays in C order.
//!
//! Fields of the crate are written as `float64` with the grid layout of
//! [`crate::grid`]: a scalar field has shape `(ny, nx)`, `V[j, i] = v(X_i, Y_j)`.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

const MAGIC: &[u8] = b"\x93NUMPY";

/// An n-dimensional `f64` array read from or written to an NPY file (C order).
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// Shape, slowest axis first.
    pub shape: Vec<usize>,
    /// Values in C (row-major) order.
    pub data: Vec<f64>,
}

impl NpyArray {
    /// Wraps `data` with `shape`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if the product of `shape` is not `data.len()`.
    pub fn new(shape: Vec<usize>, data: Vec<f64>) -> Result<Self> {
        let n = element_count(&shape);
        if n != Some(data.len()) {
            let n = n.map_or("more".into(), |n| n.to_string());
            return Err(Error::ShapeMismatch {
                what: "npy array",
                expected: format!("{n} values for shape {shape:?}"),
                found: format!("{} values", data.len()),
            });
        }
        Ok(Self { shape, data })
    }
}

/// Reads an NPY file of `float64` or `float32` values (converted to `f64`).
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; [`Error::Format`] if it is not an NPY file,
/// is truncated, is in Fortran order or has another dtype.
pub fn read(path: impl AsRef<Path>) -> Result<NpyArray> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes).map_err(|reason| Error::format(path, reason))
}

/// Writes `data` with `shape` as a C-ordered little-endian `float64` NPY file (v1.0).
///
/// # Errors
/// [`Error::ShapeMismatch`] if the shape does not match the data; [`Error::Io`] on write
/// failure.
pub fn write(path: impl AsRef<Path>, shape: &[usize], data: &[f64]) -> Result<()> {
    let path = path.as_ref();
    let n = element_count(shape);
    if n != Some(data.len()) {
        let n = n.map_or("more".into(), |n| n.to_string());
        return Err(Error::ShapeMismatch {
            what: "npy output",
            expected: format!("{n} values for shape {shape:?}"),
            found: format!("{} values", data.len()),
        });
    }
    let shape_txt = match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // pad so that magic + 2 version bytes + 2 length bytes + header is a multiple of 64
    let unpadded = MAGIC.len() + 2 + 2 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    let mut file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    file.write_all(&out).map_err(|e| Error::io(path, e))
}

fn parse(bytes: &[u8]) -> std::result::Result<NpyArray, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an NPY file (bad magic)".into());
    }
    let major = bytes[6];
    let (header_len, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated NPY header".into());
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(format!("unsupported NPY version {v}")),
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or("truncated NPY header")?;
    let header = std::str::from_utf8(header).map_err(|_| "NPY header is not text")?;
    let descr = dict_value(header, "descr").ok_or("NPY header has no 'descr'")?;
    let descr = descr.trim().trim_matches(|c| c == '\'' || c == '"');
    let width = match descr {
        "<f8" | "=f8" | "f8" => 8,
        "<f4" | "=f4" | "f4" => 4,
        other => {
            return Err(format!(
                "dtype {other} is not supported (need little-endian float64 or float32)"
            ))
        }
    };
    let fortran = dict_value(header, "fortran_order").ok_or("NPY header has no 'fortran_order'")?;
    if fortran.trim().starts_with("True") {
        return Err("Fortran-ordered arrays are not supported (save with C order)".into());
    }
    let shape_txt = dict_value(header, "shape").ok_or("NPY header has no 'shape'")?;
    let shape = parse_shape(shape_txt)?;
    let body = &bytes[start + header_len..];
    let (n, needed) = element_count(&shape)
        .and_then(|n| Some((n, n.checked_mul(width)?)))
        .ok_or_else(|| format!("NPY shape {shape:?} has more values than any file can hold"))?;
    if body.len() < needed {
        return Err(format!(
            "truncated NPY data: shape {shape:?} needs {needed} bytes, file has {}",
            body.len()
        ));
    }
    let data = if width == 8 {
        body[..8 * n]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")))
            .collect()
    } else {
        body[..4 * n]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4-byte chunk")) as f64)
            .collect()
    };
    Ok(NpyArray { shape, data })
}

/// The raw text of the value of `key` in a Python dict literal (up to the next
/// top-level comma or the closing brace).
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pos = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[pos + key.len() + 2..];
    let rest = &rest[rest.find(':')? + 1..];
    let mut depth = 0usize;
    for (k, c) in rest.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth = depth.saturating_sub(1),
            ',' | '}' if depth == 0 => return Some(&rest[..k]),
            _ => {}
        }
    }
    Some(rest)
}

/// The number of values of an array of `shape` (`None` if it overflows `usize`).
fn element_count(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d))
}

fn parse_shape(text: &str) -> std::result::Result<Vec<usize>, String> {
    let inner = text
        .trim()
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| format!("bad NPY shape {text}"))?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| format!("bad NPY shape {text}"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_rejections() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let data: Vec<f64> = (0..24).map(|x| x as f64 * 0.5 - 3.0).collect();
        write(&p, &[2, 3, 4], &data).unwrap();
        let a = read(&p).unwrap();
        assert_eq!(a.shape, vec![2, 3, 4]);
        assert_eq!(a.data, data);
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!((bytes.len() - 8 * 24) % 64, 0, "header is 64-byte aligned");
        // truncated
        std::fs::write(&p, &bytes[..bytes.len() - 3]).unwrap();
        assert!(matches!(read(&p), Err(Error::Format { .. })));
        // not npy
        std::fs::write(&p, b"hello world, not numpy").unwrap();
        assert!(matches!(read(&p), Err(Error::Format { .. })));
        // wrong dtype
        let mut bad = bytes.clone();
        let at = bad.windows(3).position(|w| w == b"<f8").unwrap();
        bad[at + 1] = b'i';
        std::fs::write(&p, &bad).unwrap();
        let err = read(&p).unwrap_err().to_string();
        assert!(err.contains("dtype"), "{err}");
        // 1-d shape syntax
        write(&p, &[5], &[1.0; 5]).unwrap();
        assert_eq!(read(&p).unwrap().shape, vec![5]);
    }
}
