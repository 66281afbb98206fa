//! Semantic maps as scenes: the two file forms read back what was written, SemExp's frames,
//! and a synthetic three-room map whose navigable area, door and objects are known.

use std::io::Write;
use topvnav_core::{Category, WorldPoint};
use topvnav_semmap::import::{import, ImportConfig};
use topvnav_semmap::map::{read_maps, SemanticMap};
use topvnav_sim::{BodyConfig, NavGrid, World};

use topvnav_semmap::npz::{map_arrays, npy_bytes as npy};

fn write_npz(path: &std::path::Path, entries: &[(&str, Vec<u8>)]) {
    topvnav_semmap::npz::write_npz(path, entries).unwrap();
}

const ROWS: usize = 80;
const COLS: usize = 120;

/// Three rooms on 80 × 120 cells of 5 cm (4 m × 6 m), 0.25 m of non-floor between them:
/// A (rows 5–34, cols 5–54), B (rows 5–34, cols 60–114), C (rows 40–74, cols 5–114). A door
/// of 16 cells (0.8 m) joins A and B at rows 15–30, one joins A and C at cols 20–35; B and C
/// share no door. A chair (10 × 8 cells) and a couch stand in A, a vase in B.
fn three_rooms() -> Vec<(&'static str, Vec<u8>)> {
    let mut sem = vec![0u8; 4 * ROWS * COLS];
    let mut set = |ch: usize, rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| {
        for r in rows {
            for c in cols.clone() {
                sem[ch * ROWS * COLS + r * COLS + c] = 1;
            }
        }
    };
    set(0, 5..35, 5..55);
    set(0, 5..35, 60..115);
    set(0, 40..75, 5..115);
    set(0, 15..31, 55..60);
    set(0, 35..40, 20..36);
    // The chair's and couch's cells are not floor (they stand on it): cut them out.
    let chair = (10..20, 10..18);
    let couch = (25..32, 30..50);
    let vase = (12..14, 80..82);
    set(1, chair.0.clone(), chair.1.clone());
    set(2, couch.0.clone(), couch.1.clone());
    set(3, vase.0.clone(), vase.1.clone());
    for (rows, cols) in [chair, couch, vase] {
        for r in rows {
            for c in cols.clone() {
                sem[r * COLS + c] = 0;
            }
        }
    }
    let mut arrays = map_arrays(&sem, [4, ROWS, COLS], &["chair", "couch", "vase"], [2.0, -3.0]);
    arrays.push(("resolution", npy("<f8", &[], &0.05f64.to_le_bytes())));
    arrays
}

fn three_room_map() -> SemanticMap {
    // One file per call: the tests run in parallel.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("topvnav-semmap-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rooms.npz");
    write_npz(&path, &three_rooms());
    let mut maps = read_maps(&path).unwrap();
    assert_eq!(maps.len(), 1);
    maps.remove(0)
}

#[test]
fn an_npz_map_reads_back_its_channels_names_and_frame() {
    let m = three_room_map();
    assert_eq!((m.scene.as_str(), m.rows, m.cols, m.resolution), ("rooms", ROWS, COLS, 0.05));
    assert_eq!(m.channels.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), ["chair", "couch", "vase"]);
    assert_eq!(
        m.floor_cells.iter().filter(|&&f| f).count(),
        30 * 50 + 30 * 55 + 35 * 110 + 16 * 5 + 5 * 16 - 80 - 140 - 4
    );
    // origin [x, z] = [2, -3]: cell (0, 0)'s centre is Habitat (2.025, -2.975), ours (2.025, 2.975).
    let c = m.cell_centre(0, 0);
    assert!((c.x - 2.025).abs() < 1e-12 && (c.y - 2.975).abs() < 1e-12, "{c:?}");
}

#[test]
fn semexp_frames_put_a_habitat_position_in_the_cell_semexp_computes() {
    // SemExp: row = int((hx − origin[1]/100)·20), col = int((hz − origin[0]/100)·20).
    let origin_cm = [-120.0, 350.0];
    let m = SemanticMap {
        scene: "s".into(),
        floor: "0".into(),
        rows: 40,
        cols: 40,
        resolution: 0.05,
        origin: (origin_cm[1] / 100.0, origin_cm[0] / 100.0),
        floor_height: 0.0,
        floor_cells: vec![true; 1600],
        channels: Vec::new(),
    };
    let (hx, hz) = (4.01, -0.27);
    let semexp = (((hx - 3.5) * 20.0) as usize, ((hz + 1.2) * 20.0) as usize);
    assert_eq!(semexp, (10, 18));
    // Habitat (x, z) is our (x, −z).
    assert_eq!(m.cell_of(WorldPoint::new(hx, -hz)), Some(semexp));
    let back = m.cell_centre(10, 18);
    assert!((back.x - 4.025).abs() < 1e-9 && (back.y - 0.275).abs() < 1e-9, "{back:?}");
}

#[test]
fn a_semexp_pbz2_reads_back_scene_floor_origin_and_channels() {
    // pickle.dumps({'Home': {0: {'sem_map': np.array([[[0, 1], [1, 0]], [[0, 0], [0, 1]]],
    // dtype=np.float64), 'origin': np.array([-120, 350]), 'floor_height': 0.25}}}, protocol=4),
    // bz2-compressed as SemExp writes its *_info.pbz2.
    let pickle: &[u8] = b"\x80\x04\x95Z\x01\x00\x00\x00\x00\x00\x00}\x94\x8c\x04Home\x94}\x94K\x00}\x94(\x8c\x07sem_map\x94\x8c\x15numpy.core.multiarray\x94\x8c\x0c_reconstruct\x94\x93\x94\x8c\x05numpy\x94\x8c\x07ndarray\x94\x93\x94K\x00\x85\x94C\x01b\x94\x87\x94R\x94(K\x01K\x02K\x02K\x02\x87\x94h\x08\x8c\x05dtype\x94\x93\x94\x8c\x02f8\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C@\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x94t\x94b\x8c\x06origin\x94h\x07h\nK\x00\x85\x94h\x0c\x87\x94R\x94(K\x01K\x02\x85\x94h\x11\x8c\x02i8\x94\x89\x88\x87\x94R\x94(K\x03h\x15NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C\x10\x88\xff\xff\xff\xff\xff\xff\xff^\x01\x00\x00\x00\x00\x00\x00\x94t\x94b\x8c\x0cfloor_height\x94G?\xd0\x00\x00\x00\x00\x00\x00uss.";
    let dir = std::env::temp_dir().join(format!("topvnav-semmap-pbz2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("train_info.pbz2");
    let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
    enc.write_all(pickle).unwrap();
    std::fs::write(&path, enc.finish().unwrap()).unwrap();
    let maps = read_maps(&path).unwrap();
    assert_eq!(maps.len(), 1);
    let m = &maps[0];
    assert_eq!((m.scene.as_str(), m.floor.as_str(), m.rows, m.cols, m.floor_height), ("Home", "0", 2, 2, 0.25));
    assert_eq!(m.origin, (3.5, -1.2));
    assert_eq!(m.floor_cells, vec![false, true, true, false]);
    assert_eq!(m.channels, vec![("chair".to_string(), vec![false, false, false, true])]);
    // A cut-off file names itself.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_maps(&path).unwrap_err().to_string();
    assert!(e.starts_with(&path.display().to_string()), "{e}");
}

#[test]
fn a_broken_npz_names_the_file_and_the_array() {
    let dir = std::env::temp_dir().join(format!("topvnav-semmap-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.npz");
    let mut entries = three_rooms();
    entries.retain(|(n, _)| *n != "categories");
    write_npz(&path, &entries);
    let e = read_maps(&path).unwrap_err().to_string();
    assert!(e.contains("bad.npz: categories: missing"), "{e}");
    let mut entries = three_rooms();
    entries[0].1.truncate(500);
    write_npz(&path, &entries);
    let e = read_maps(&path).unwrap_err().to_string();
    assert!(e.contains("bad.npz: sem_map:") && e.contains("bytes"), "{e}");
}

#[test]
fn three_rooms_import_with_the_floor_the_growth_gives_and_their_doors() {
    let m = three_room_map();
    let cfg = ImportConfig::default();
    let done = import(&m, &cfg).unwrap();
    let r = &done.report;
    assert_eq!(r.rooms, 1, "the three rooms are one floor joined by two doors");
    assert_eq!(r.unmapped.get("vase"), Some(&1), "{:?}", r.unmapped);
    let world = World::new(done.scene.clone());
    let body = BodyConfig::default();
    let grid = NavGrid::build(&world, body.radius, body.height, 0.05);
    // The floor channel grown by 2 cells (a disk, as SemExp's planner grows it) with what
    // stands on it is the floor; walls stand on the cells just outside. The body's centre can
    // be wherever it keeps its radius from the walls and the objects' boxes.
    let floor = |r: isize, c: isize| -> bool {
        (0..=2isize).any(|dr| {
            (0..=2isize).any(|dc| {
                dr * dr + dc * dc <= 4 && {
                    [(r - dr, c - dc), (r - dr, c + dc), (r + dr, c - dc), (r + dr, c + dc)].iter().any(|&(rr, cc)| {
                        rr >= 0
                            && cc >= 0
                            && (rr as usize) < ROWS
                            && (cc as usize) < COLS
                            && m.floor_cells[rr as usize * COLS + cc as usize]
                    })
                }
            })
        })
    };
    let solid = |r: isize, c: isize| -> bool {
        let named = m.channels[..2].iter().any(|(_, cells)| {
            r >= 0 && c >= 0 && (r as usize) < ROWS && (c as usize) < COLS && cells[r as usize * COLS + c as usize]
        });
        !floor(r, c) || named
    };
    // Expected: no solid cell within the body's radius (cell centres 5 cm apart).
    let reach = (body.radius / 0.05).ceil() as isize + 1;
    let expected = |r: isize, c: isize| -> bool {
        !solid(r, c)
            && (-reach..=reach).all(|dr| {
                (-reach..=reach).all(|dc| {
                    // Distance from this cell's centre to the other cell's square.
                    let gap = |d: isize| ((d.abs() as f64) - 0.5).max(0.0) * 0.05;
                    gap(dr).hypot(gap(dc)) >= body.radius || !solid(r + dr, c + dc)
                })
            })
    };
    let (mut agree, mut off_by_more) = (0, Vec::new());
    for r in 0..ROWS as isize {
        for c in 0..COLS as isize {
            let p = m.cell_centre(r as usize, c as usize);
            let got = grid.is_navigable_at(p);
            if got == expected(r, c) {
                agree += 1;
            } else if (-1..=1).all(|dr| (-1..=1).all(|dc| expected(r + dr, c + dc) != got)) {
                off_by_more.push((r, c, got));
            }
        }
    }
    assert!(
        off_by_more.is_empty(),
        "{} cells off by more than one cell: {:?}",
        off_by_more.len(),
        &off_by_more[..off_by_more.len().min(10)]
    );
    assert!(agree as f64 > 0.95 * (ROWS * COLS) as f64, "{agree} cells agree");
    // A floor cell 0.1 m inside the channel's edge keeps the clearance it had (growth 0.1 m
    // outward, radius 0.18 m): in room A, 2 cells from its north edge.
    assert!(grid.is_navigable_at(m.cell_centre(7, 30)) && !grid.is_navigable_at(m.cell_centre(5, 30)));
    // Through the doors: B to C only by way of A, which is longer than the straight line.
    let (b, c) = (m.cell_centre(20, 90), m.cell_centre(60, 90));
    let (start, goal) = (grid.cell_of(b).unwrap(), grid.cell_of(c).unwrap());
    let _ = goal;
    let field = grid.distance_field(&[start]);
    let d = field.at_point(&grid, c);
    assert!(d.is_finite(), "C is not reachable from B");
    // By hand: from B (row 20, col 90) west to A's door at about col 57, then south-west to
    // A's door to C (rows 35–39, cols 20–35), then east to (60, 90): at least 1.65 m + 1.7 m +
    // 2.75 m.
    assert!(f64::from(d) > 6.0 && f64::from(d) < 9.0, "B to C {d} m (straight: {:.1} m)", b.distance(c));
}

#[test]
fn each_part_of_a_category_channel_is_one_object_with_its_footprint() {
    let m = three_room_map();
    let done = import(&m, &ImportConfig::default()).unwrap();
    let objects = &done.scene.objects;
    assert_eq!(objects.len(), 2, "{objects:?}");
    let chair = objects.iter().find(|o| o.category == Category::Chair).unwrap();
    let sofa = objects.iter().find(|o| o.category == Category::Sofa).unwrap();
    // The chair: rows 10–19 (0.5 m along our x), cols 10–17 (0.4 m along our y), 0.9 m tall.
    let b = &chair.boxes[0];
    assert!((b.size[0] - 0.5).abs() < 1e-9 && (b.size[1] - 0.4).abs() < 1e-9 && b.size[2] == 0.9, "{b:?}");
    let (c0, c1) = (m.cell_centre(10, 10), m.cell_centre(19, 17));
    let mid = WorldPoint::new((c0.x + c1.x) / 2.0, (c0.y + c1.y) / 2.0);
    assert!(b.center.distance(mid) < 1e-9, "{:?} vs {mid:?}", b.center);
    let s = &sofa.boxes[0];
    assert!((s.size[0] - 0.35).abs() < 1e-9 && (s.size[1] - 1.0).abs() < 1e-9, "{s:?}");
    assert_eq!(done.report.objects.get("chair"), Some(&1));
    assert_eq!(done.report.objects.get("sofa"), Some(&1));
}
