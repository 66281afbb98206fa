//! NumPy's `.npy` arrays and `.npz` archives of them (`np.savez`, `np.savez_compressed`),
//! read without NumPy: the array header (`{'descr': '<f8', 'fortran_order': False,
//! 'shape': (16, 234, 216), }`) and the raw data after it.

use crate::pickle::{byte_size, Dtype, NdArray};
use std::io::Read;
use std::sync::Arc;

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

/// Why a shape is refused, in words.
pub type Reason = String;

/// A caller's check of an array's name, shape and type before its bytes are read.
pub type ShapeCheck<'a> = &'a dyn Fn(&str, &[usize], &Dtype) -> Result<(), Reason>;

/// The most bytes an `.npy` header may have (NumPy writes under 200).
const MAX_HEADER: usize = 64 * 1024;

/// The most entries an `.npz` archive may list (a map has five).
pub const MAX_ENTRIES: usize = 1000;

/// Parses one `.npy` file's bytes.
pub fn parse_npy(bytes: &[u8], name: &str) -> Result<NdArray, NpyError> {
    read_npy(&mut &bytes[..], name, u64::MAX, &|_, _, _| Ok(()))
}

/// Reads one `.npy` array from `r`, its header first: the shape is checked by `check` and
/// its bytes against `budget` before anything is allocated, then exactly those bytes are
/// read and nothing may follow them.
fn read_npy(r: &mut dyn Read, name: &str, budget: u64, check: ShapeCheck<'_>) -> Result<NdArray, NpyError> {
    let bad = |what: &str| NpyError::Array { array: name.to_string(), what: what.to_string() };
    let mut lead = [0u8; 8];
    r.read_exact(&mut lead).map_err(|_| bad("not a .npy array (shorter than its magic)"))?;
    if &lead[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy array (no \\x93NUMPY magic)"));
    }
    let len = match lead[6] {
        1 => {
            let mut l = [0u8; 2];
            r.read_exact(&mut l).map_err(|_| bad("the header runs past the end"))?;
            usize::from(u16::from_le_bytes(l))
        }
        2 | 3 => {
            let mut l = [0u8; 4];
            r.read_exact(&mut l).map_err(|_| bad("the header runs past the end"))?;
            u32::from_le_bytes(l) as usize
        }
        v => return Err(bad(&format!(".npy format version {v}"))),
    };
    if len > MAX_HEADER {
        return Err(bad(&format!("a header of {len} bytes (at most {MAX_HEADER})")));
    }
    let mut header = vec![0u8; len];
    r.read_exact(&mut header).map_err(|_| bad("the header runs past the end"))?;
    let header = std::str::from_utf8(&header).map_err(|_| bad("the header is not text"))?;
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
    check(name, &shape, &dtype).map_err(|e| bad(&e))?;
    let need = byte_size(&shape, &dtype).map(|n| n as u64).filter(|&n| n <= budget).ok_or_else(|| {
        bad(&format!(
            "shape {shape:?} of {}-byte elements needs {}; at most {budget} bytes are left of what the archive may inflate to",
            dtype.size,
            byte_size(&shape, &dtype).map_or("more than 2^64 bytes".to_string(), |n| format!("{n} bytes"))
        ))
    })?;
    let mut data = Vec::with_capacity(need.min(64 << 20) as usize);
    r.take(need).read_to_end(&mut data)?;
    if data.len() as u64 != need {
        return Err(bad(&format!(
            "shape {shape:?} of {}-byte elements needs {need} bytes, the file has {}",
            dtype.size,
            data.len()
        )));
    }
    let mut more = [0u8; 1];
    if r.read(&mut more)? > 0 {
        return Err(bad(&format!("more bytes follow the {need} that shape {shape:?} needs")));
    }
    NdArray::new(shape, dtype, Arc::new(data)).map_err(|e| bad(&e))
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

/// The arrays of an `.npz` archive (the file `path`) that `wanted` names, by name (without
/// `.npy`), in archive order: other entries are never inflated. Each array's header is read
/// first and `check(name, shape, dtype)` asked before its bytes are; what all of them
/// inflate to is capped as the semantic-map kind's ([`topvnav_files::Kind::SemanticMap`]).
pub fn read_npz(
    r: impl Read + std::io::Seek,
    path: &std::path::Path,
    wanted: &[&str],
    check: ShapeCheck<'_>,
) -> Result<Vec<(String, NdArray)>, NpyError> {
    let kind = topvnav_files::Kind::SemanticMap;
    let cap = kind.inflated_limit().unwrap_or(kind.limit());
    let mut zip = zip::ZipArchive::new(r)?;
    if zip.len() > MAX_ENTRIES {
        return Err(NpyError::Array {
            array: String::new(),
            what: format!("the archive lists {} entries (at most {MAX_ENTRIES})", zip.len()),
        });
    }
    let mut out: Vec<(String, NdArray)> = Vec::new();
    let mut used = 0u64;
    for i in 0..zip.len() {
        let entry = zip.by_index(i)?;
        let name = entry.name().strip_suffix(".npy").unwrap_or(entry.name()).to_string();
        if !wanted.contains(&name.as_str()) {
            continue;
        }
        if out.iter().any(|(n, _)| *n == name) {
            return Err(NpyError::Array { array: name, what: "the archive holds two arrays of this name".into() });
        }
        let mut counted = topvnav_files::Inflating::with_limit(entry, path, kind, cap - used);
        let array = read_npy(&mut counted, &name, cap - used, check)?;
        used += counted.inflated();
        out.push((name, array));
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
