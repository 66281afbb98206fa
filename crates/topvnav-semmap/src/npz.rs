//! NumPy's `.npy` arrays and `.npz` archives of them (`np.savez`, `np.savez_compressed`),
//! read without NumPy: the array header (`{'descr': '<f8', 'fortran_order': False,
//! 'shape': (16, 234, 216), }`) and the raw data after it.

use crate::pickle::{Dtype, NdArray};
use std::io::Read;

/// An error of an `.npy` or `.npz` file, naming the array where there is one.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    /// The archive could not be read.
    #[error("{0}")]
    Zip(#[from] zip::result::ZipError),
    /// An entry could not be read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// An array is not in a form this reader takes.
    #[error("{array}: {what}")]
    Array {
        /// The array's name in the archive.
        array: String,
        /// What is wrong.
        what: String,
    },
}

/// Parses one `.npy` file's bytes.
pub fn parse_npy(bytes: &[u8], name: &str) -> Result<NdArray, NpyError> {
    let bad = |what: &str| NpyError::Array { array: name.to_string(), what: what.to_string() };
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy array (no \\x93NUMPY magic)"));
    }
    let (len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(bad(&format!(".npy format version {v}"))),
    };
    let header = bytes.get(start..start + len).ok_or_else(|| bad("the header runs past the end"))?;
    let header = std::str::from_utf8(header).map_err(|_| bad("the header is not text"))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))? + key.len() + 2;
        Some(header[at..].trim_start().strip_prefix(':')?.trim_start())
    };
    let descr =
        field("descr").and_then(|s| s.strip_prefix('\'')?.split('\'').next()).ok_or_else(|| bad("no 'descr'"))?;
    let dtype = Dtype::parse(descr).ok_or_else(|| bad(&format!("the element type {descr:?} is not read")))?;
    let fortran = field("fortran_order").ok_or_else(|| bad("no 'fortran_order'"))?.starts_with("True");
    let shape_text =
        field("shape").and_then(|s| s.strip_prefix('(')?.split(')').next()).ok_or_else(|| bad("no 'shape'"))?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| bad(&format!("the shape ({shape_text}) is not whole numbers"))))
        .collect::<Result<_, _>>()?;
    if fortran && shape.iter().filter(|&&n| n > 1).count() > 1 {
        return Err(bad("a Fortran-ordered array (save it with np.ascontiguousarray)"));
    }
    let data = &bytes[start + len..];
    let n: usize = shape.iter().product();
    if n.checked_mul(dtype.size) != Some(data.len()) {
        return Err(bad(&format!(
            "shape {shape:?} of {}-byte elements needs {} bytes, the file has {}",
            dtype.size,
            n * dtype.size,
            data.len()
        )));
    }
    Ok(NdArray { shape, dtype, data: data.to_vec() })
}

/// The bytes of a version-1.0 `.npy` file as `np.save` writes them (the header padded to a
/// multiple of 64 bytes), for writing maps in the `.npz` form from Rust.
pub fn npy_bytes(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend((h.len() as u16).to_le_bytes());
    b.extend(h.as_bytes());
    b.extend(data);
    b
}

/// The arrays of the documented `.npz` map form (docs/real-homes.md): `sem_map` of shape
/// `[C, H, W]` as bytes (channel 0 the floor), the `C − 1` category names, and the origin
/// (Habitat `[x, z]` of cell (0, 0), metres); ready for [`write_npz`].
pub fn map_arrays(sem: &[u8], shape: [usize; 3], names: &[&str], origin: [f64; 2]) -> Vec<(&'static str, Vec<u8>)> {
    let width = names.iter().map(|n| n.chars().count()).max().unwrap_or(1).max(1);
    let utf32: Vec<u8> = names
        .iter()
        .flat_map(|n| {
            let mut cps: Vec<u32> = n.chars().map(|c| c as u32).collect();
            cps.resize(width, 0);
            cps.into_iter().flat_map(u32::to_le_bytes).collect::<Vec<u8>>()
        })
        .collect();
    let origin: Vec<u8> = origin.iter().flat_map(|v| v.to_le_bytes()).collect();
    vec![
        ("sem_map", npy_bytes("|u1", &shape, sem)),
        ("categories", npy_bytes(&format!("<U{width}"), &[names.len()], &utf32)),
        ("origin", npy_bytes("<f8", &[2], &origin)),
    ]
}

/// Writes an `.npz` archive of `.npy` files (stored uncompressed, as `np.savez` does).
pub fn write_npz(path: &std::path::Path, arrays: &[(&str, Vec<u8>)]) -> Result<(), NpyError> {
    use std::io::Write;
    let mut z = zip::ZipWriter::new(std::fs::File::create(path)?);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in arrays {
        z.start_file(format!("{name}.npy"), opts)?;
        z.write_all(bytes)?;
    }
    z.finish()?;
    Ok(())
}

/// Every array of an `.npz` archive, by name (without `.npy`), in archive order.
pub fn read_npz(r: impl Read + std::io::Seek) -> Result<Vec<(String, NdArray)>, NpyError> {
    let mut zip = zip::ZipArchive::new(r)?;
    let mut out = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i)?;
        let name = entry.name().trim_end_matches(".npy").to_string();
        let mut bytes = Vec::with_capacity(entry.size().min(1 << 28) as usize);
        entry.read_to_end(&mut bytes)?;
        out.push((name.clone(), parse_npy(&bytes, &name)?));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
        npy_bytes(descr, shape, data)
    }

    #[test]
    fn an_npy_header_gives_shape_type_and_values() {
        let data: Vec<u8> = [1i16, 2, 3, 4, 5, 6].iter().flat_map(|v| v.to_le_bytes()).collect();
        let a = parse_npy(&npy("<i2", &[2, 3], &data), "x").unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.to_f64().unwrap(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        // A 0-d array and a 1-tuple shape.
        assert_eq!(parse_npy(&npy("<f8", &[], &2.5f64.to_le_bytes()), "r").unwrap().to_f64().unwrap(), vec![2.5]);
        let s = parse_npy(
            &npy("<U3", &[2], &"ab\0cde".chars().flat_map(|c| (c as u32).to_le_bytes()).collect::<Vec<_>>()),
            "c",
        )
        .unwrap();
        assert_eq!(s.to_strings().unwrap(), vec!["ab".to_string(), "cde".to_string()]);
        // The wrong amount of data names the array and both sizes.
        let e = parse_npy(&npy("<i2", &[2, 3], &data[..10]), "sem_map").unwrap_err().to_string();
        assert!(e.starts_with("sem_map:") && e.contains("12 bytes") && e.contains("has 10"), "{e}");
        let e = parse_npy(&npy("<c16", &[1], &[0; 16]), "m").unwrap_err().to_string();
        assert!(e.contains("c16"), "{e}");
    }
}
