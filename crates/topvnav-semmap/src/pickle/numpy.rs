//! NumPy's arrays as its pickles and `.npy` files carry them: a type string, a shape and
//! the raw bytes in C order.

use std::sync::Arc;

/// The element type of a NumPy array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dtype {
    /// `f` float, `i` signed, `u` unsigned, `b` bool, `U` unicode string.
    pub kind: char,
    /// Bytes per element (for `U`: 4 per character).
    pub size: usize,
    /// Little-endian (or single bytes).
    pub little: bool,
}

impl Dtype {
    /// Parses a NumPy type string (`<f8`, `|u1`, `f4`, `b1`, `<U12`, `bool`, `float64`).
    pub fn parse(s: &str) -> Option<Dtype> {
        let (little, body) = match s.as_bytes().first()? {
            b'<' | b'|' | b'=' => (true, &s[1..]),
            b'>' => (false, &s[1..]),
            _ => (true, s),
        };
        let named = match body {
            "bool" | "?" => Some(('b', 1)),
            "float64" | "double" => Some(('f', 8)),
            "float32" => Some(('f', 4)),
            "int64" => Some(('i', 8)),
            "int32" => Some(('i', 4)),
            "uint8" => Some(('u', 1)),
            _ => None,
        };
        let (kind, size) = match named {
            Some(n) => n,
            None => {
                let kind = body.chars().next()?;
                let n: usize = body.get(kind.len_utf8()..)?.parse().ok()?;
                match kind {
                    // A string of up to 2^20 characters a cell: far beyond any category name.
                    'U' if (1..=1 << 20).contains(&n) => ('U', n * 4),
                    'f' | 'i' | 'u' | 'b' => (kind, n),
                    _ => return None,
                }
            }
        };
        let ok = match kind {
            'f' => size == 4 || size == 8,
            'i' | 'u' => matches!(size, 1 | 2 | 4 | 8),
            'b' => size == 1,
            _ => size > 0,
        };
        ok.then_some(Dtype { kind, size, little })
    }
}

/// A NumPy array: shape, element type and the raw bytes in C order (shared, not copied,
/// between the values that hold the same array).
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    /// Extent along each axis.
    pub shape: Vec<usize>,
    /// The element type.
    pub dtype: Dtype,
    /// `shape.iter().product() * dtype.size` bytes, row-major.
    pub data: Arc<Vec<u8>>,
}

impl NdArray {
    /// An array of `shape` and `dtype` over `data`, or why the sizes do not agree.
    pub fn new(shape: Vec<usize>, dtype: Dtype, data: Arc<Vec<u8>>) -> Result<NdArray, String> {
        let bytes = byte_size(&shape, &dtype);
        if bytes != Some(data.len()) {
            return Err(format!(
                "shape {shape:?} of {}-byte elements needs {} bytes, the file has {}",
                dtype.size,
                bytes.map_or("more than 2^64".to_string(), |b| b.to_string()),
                data.len()
            ));
        }
        Ok(NdArray { shape, dtype, data })
    }

    /// Elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// True for an array of no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Element `i` as a number (bools 0/1), or None for strings.
    fn number(&self, b: &[u8]) -> Option<f64> {
        let d = &self.dtype;
        let mut a = [0u8; 8];
        a[..b.len()].copy_from_slice(b);
        if !d.little {
            a[..b.len()].reverse();
        }
        Some(match (d.kind, d.size) {
            ('f', 8) => f64::from_le_bytes(a),
            ('f', 4) => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            ('i', n) => {
                let shift = 64 - 8 * n as u32;
                ((i64::from_le_bytes(a) << shift) >> shift) as f64
            }
            ('u', _) => u64::from_le_bytes(a) as f64,
            ('b', 1) => f64::from(u8::from(a[0] != 0)),
            _ => return None,
        })
    }

    /// Every element as a number (bools 0/1), or None for strings.
    pub fn to_f64(&self) -> Option<Vec<f64>> {
        self.data.chunks_exact(self.dtype.size).map(|b| self.number(b)).collect()
    }

    /// Whether each element is above 0 (NaN is not), one flag a byte: what a map's cell
    /// being set means, without a float per cell.
    pub fn positive(&self) -> Option<Vec<bool>> {
        if self.dtype.kind == 'U' {
            return None;
        }
        self.data.chunks_exact(self.dtype.size).map(|b| self.number(b).map(|v| v > 0.0)).collect()
    }

    /// Every element of a unicode array as a string (NumPy's fixed-width UTF-32, padded with
    /// NULs), or None for numbers.
    pub fn to_strings(&self) -> Option<Vec<String>> {
        if self.dtype.kind != 'U' {
            return None;
        }
        let little = self.dtype.little;
        Some(
            self.data
                .chunks_exact(self.dtype.size)
                .map(|e| {
                    e.chunks_exact(4)
                        .map(|c| {
                            let b = [c[0], c[1], c[2], c[3]];
                            if little {
                                u32::from_le_bytes(b)
                            } else {
                                u32::from_be_bytes(b)
                            }
                        })
                        .take_while(|&u| u != 0)
                        .filter_map(char::from_u32)
                        .collect()
                })
                .collect(),
        )
    }
}

/// The bytes an array of `shape` and `dtype` holds, None past `usize`.
pub fn byte_size(shape: &[usize], dtype: &Dtype) -> Option<usize> {
    shape.iter().try_fold(dtype.size, |n, &d| n.checked_mul(d))
}
