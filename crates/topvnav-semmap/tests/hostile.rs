//! Hostile map files, as an attacker or an unlucky user would hand them to `topvnav scenes
//! import-semantic-maps`: FIFOs and devices, streams that inflate without end, arrays whose
//! headers ask for gigabytes, resolutions no map has, pickles that share their objects as
//! Python shares them, and keys that collide. Each is an error naming the file and the
//! cause, or the right reading; nothing blocks, aborts or allocates what the file claims.

use std::io::Write;
use std::path::{Path, PathBuf};
use topvnav_semmap::map::read_maps;
use topvnav_semmap::npz::{map_arrays, npy_bytes, write_npz};

/// A fresh folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topvnav-semmap-hostile-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `bytes` bz2-compressed.
fn bz2(bytes: &[u8]) -> Vec<u8> {
    let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// A 2 × 2 map of one floor and one chair channel in the `.npz` form, with `extra` arrays.
fn small_npz(path: &Path, extra: &[(&'static str, Vec<u8>)]) {
    let sem = [0u8, 1, 1, 0, 0, 0, 0, 1];
    let mut arrays = map_arrays(&sem, [2, 2, 2], &["chair"], [0.0, 0.0]);
    arrays.extend(extra.iter().cloned());
    write_npz(path, &arrays).unwrap();
}

#[test]
fn fifos_and_devices_are_refused_before_a_byte_is_read() {
    let d = tmp("fifo");
    for name in ["fifo.pbz2", "fifo.npz", "fifo.pkl"] {
        let p = d.join(name);
        if !std::process::Command::new("mkfifo").arg(&p).status().is_ok_and(|s| s.success()) {
            return;
        }
        let e = read_maps(&p).unwrap_err().to_string();
        assert_eq!(e, format!("{} is a FIFO, not a regular file", p.display()));
    }
    // A link to /dev/zero is followed (a user's input) and still refused.
    let zero = d.join("zero.pbz2");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let e = read_maps(&zero).unwrap_err().to_string();
    assert!(e.ends_with("is a character device, not a regular file"), "{e}");
}

#[test]
fn a_tiny_bz2_that_inflates_past_the_cap_is_stopped_there_and_says_so() {
    // A pickle of one bytes object said to hold 2 GiB: its header, then 1 MiB of zeros
    // 1,100 times over as concatenated bz2 streams (as `pbzip2` writes them), 1.1 GiB in all
    // from a file of some 50 KB.
    let d = tmp("inflate");
    let mut head = b"\x80\x04\x8e".to_vec();
    head.extend((2u64 << 30).to_le_bytes());
    let zeros = vec![0u8; 1 << 20];
    let mut file = bz2(&head);
    let block = bz2(&zeros);
    for _ in 0..1100 {
        file.extend_from_slice(&block);
    }
    assert!(file.len() < 100_000, "{}", file.len());
    let p = d.join("bomb.pbz2");
    std::fs::write(&p, &file).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    let cap = topvnav_files::Kind::SemanticMap.inflated_limit().unwrap();
    assert_eq!(
        e,
        format!(
            "{}: inflates to more than {cap} bytes; a semantic map file may inflate to at most {cap} bytes (docs/config.md, file limits)",
            p.display()
        )
    );
}

#[test]
fn npz_headers_asking_for_gigabytes_are_refused_before_the_bytes_are_read() {
    let d = tmp("npz");
    // sem_map 1 x 20000 x 20000: 400 million cells, over the map's cell budget.
    let p = d.join("huge.npz");
    let sem = npy_bytes("|u1", &[1, 20_000, 20_000], &[]);
    write_npz(&p, &[("sem_map", sem)]).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.contains("huge.npz: sem_map: has shape [1, 20000, 20000]") && e.contains("cells a side"), "{e}");
    // 200 channels of 4000 x 4000 float64: inside the cell budget, 25.6 GB of data.
    let sem = npy_bytes("<f8", &[200, 4000, 4000], &[]);
    write_npz(&p, &[("sem_map", sem)]).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.contains("sem_map: shape [200, 4000, 4000] of 8-byte elements needs 25600000000 bytes"), "{e}");
    // A header of the right size whose data goes on: the array's bytes, then no more.
    let mut sem = npy_bytes("|u1", &[2, 2, 2], &[0, 1, 1, 0, 0, 0, 0, 1]);
    sem.extend(std::iter::repeat_n(0u8, 1 << 20));
    let mut arrays = map_arrays(&[0; 8], [2, 2, 2], &["chair"], [0.0, 0.0]);
    arrays[0].1 = sem;
    write_npz(&p, &arrays).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.contains("sem_map: more bytes follow the 8 that shape [2, 2, 2] needs"), "{e}");
}

#[test]
fn an_extra_entry_is_never_inflated_and_a_second_sem_map_is_an_error() {
    let d = tmp("extra");
    // An entry no reader asks for, not even a .npy array: passed over unread.
    let p = d.join("home.npz");
    small_npz(&p, &[("junk", b"not an array at all".to_vec())]);
    let maps = read_maps(&p).unwrap();
    assert_eq!(maps[0].floor_cells, vec![false, true, true, false]);
    // `sem_map` beside `sem_map.npy`: two arrays of one name.
    let sem = [0u8, 1, 1, 0, 0, 0, 0, 1];
    let mut arrays: Vec<(String, Vec<u8>)> =
        map_arrays(&sem, [2, 2, 2], &["chair"], [0.0, 0.0]).into_iter().map(|(n, b)| (format!("{n}.npy"), b)).collect();
    arrays.push(("sem_map".into(), npy_bytes("|u1", &[1, 1, 1], &[1])));
    let mut z = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
    for (name, bytes) in &arrays {
        z.start_file(name.as_str(), zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.contains("sem_map: the archive holds two arrays of this name"), "{e}");
}

#[test]
fn resolutions_and_origins_no_map_has_are_refused() {
    let d = tmp("resolution");
    let p = d.join("home.npz");
    for (res, ok) in
        [(1e-9, false), (0.009, false), (0.01, true), (0.05, true), (1.0, true), (1.5, false), (f64::NAN, false)]
    {
        small_npz(&p, &[("resolution", npy_bytes("<f8", &[], &res.to_le_bytes()))]);
        let r = read_maps(&p);
        assert_eq!(r.is_ok(), ok, "{res}: {:?}", r.err().map(|e| e.to_string()));
        if let Err(e) = r {
            assert!(e.to_string().contains("home.npz: resolution:"), "{e}");
        }
    }
    let mut arrays = map_arrays(&[0, 1, 1, 0, 0, 0, 0, 1], [2, 2, 2], &["chair"], [1e30, 0.0]);
    arrays.truncate(3);
    write_npz(&p, &arrays).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.contains("home.npz: origin:"), "{e}");
}

/// SemExp's form with two floors that share one `origin` list and one `sem_map` array
/// (memo references, as Python writes an object it meets twice), keyed by float:
/// `pickle.dumps({'Home': {0.0: {'sem_map': a, 'origin': o}, 1.0: {'sem_map': a, 'origin':
/// o}}}, protocol=4)` with `o = [-120, 350]` and `a` the uint8 array `[[[0, 1]], [[1, 1]]]`,
/// as NumPy 2.4 on Python 3.11 writes it. The list is memoised (26) before its items are
/// appended and the array (14) before its state is set: the second floor refers to both.
fn shared_pickle() -> Vec<u8> {
    b"\x80\x04\x95\xe0\x00\x00\x00\x00\x00\x00\x00}\x94\x8c\x04Home\x94}\x94(G\x00\x00\x00\x00\x00\x00\x00\x00}\x94(\x8c\x07sem_map\x94\x8c\x16numpy._core.multiarray\x94\x8c\x0c_reconstruct\x94\x93\x94\x8c\x05numpy\x94\x8c\x07ndarray\x94\x93\x94K\x00\x85\x94C\x01b\x94\x87\x94R\x94(K\x01K\x02K\x01K\x02\x87\x94h\x08\x8c\x05dtype\x94\x93\x94\x8c\x02u1\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01|\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C\x04\x00\x01\x01\x01\x94t\x94b\x8c\x06origin\x94]\x94(J\x88\xff\xff\xffM^\x01euG?\xf0\x00\x00\x00\x00\x00\x00}\x94(h\x04h\x0eh\x19h\x1auus.".to_vec()
}

#[test]
fn floors_sharing_one_array_and_one_origin_read_as_two_floors_with_both() {
    let d = tmp("shared");
    let p = d.join("home.pbz2");
    std::fs::write(&p, bz2(&shared_pickle())).unwrap();
    let maps = read_maps(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(maps.len(), 2);
    // Floors keyed 0.0 and 1.0 stay two floors.
    assert_eq!((maps[0].floor.as_str(), maps[1].floor.as_str()), ("0.0", "1.0"));
    for m in &maps {
        assert_eq!((m.rows, m.cols), (1, 2));
        assert_eq!(m.floor_cells, vec![false, true]);
        assert_eq!(m.channels[0].1, vec![true, true]);
        // SemExp's origin is centimetres, [x, z]: z first in ours.
        assert_eq!(m.origin, (3.5, -1.2));
    }
    // The same stream with bytes after its STOP is refused, naming the file.
    let mut trailing = shared_pickle();
    trailing.extend(b"garbage");
    std::fs::write(&p, bz2(&trailing)).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: not a pickle this reader takes: at byte", p.display())), "{e}");
    assert!(e.ends_with("more data follows the pickle's end (STOP)"), "{e}");
}

#[test]
fn a_deeply_nested_pickle_is_an_error_naming_the_file_not_an_abort() {
    let d = tmp("deep");
    let mut b = b"\x80\x04]".to_vec();
    b.extend(std::iter::repeat_n(0x85u8, 1_000_000));
    b.push(b'.');
    let p = d.join("deep.pbz2");
    std::fs::write(&p, bz2(&b)).unwrap();
    let e = read_maps(&p).unwrap_err().to_string();
    assert!(e.starts_with(&p.display().to_string()) && e.contains("nest more than"), "{e}");
}
