//! The habitat-lab ObjectNav dataset writer: what lands in the files is our split in
//! Habitat's frame, every goal region cell a view point (habitat-lab's own loader reads the
//! same files in python/tests/test_habitat_lab.py).

use serde_json::Value;
use std::io::Read;
use std::path::Path;
use topvnav_sim::habitat_dataset::{scene_of_id, write_habitat_dataset, HabitatDatasetError};
use topvnav_sim::{GoalRegion, House, SimConfig, Split};

fn read_gz(path: &Path) -> Value {
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).expect("file exists"))
        .read_to_string(&mut text)
        .expect("gzip");
    serde_json::from_str(&text).expect("json")
}

#[test]
fn a_split_becomes_habitat_objectnav_files_with_its_starts_goals_and_view_points() {
    let mut split = Split::named_or_file("val-mini").expect("built-in split");
    split.episodes.truncate(4);
    split.name = "four".into();
    let dir = std::env::temp_dir().join(format!("topvnav-habitat-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = SimConfig::default();
    let w = write_habitat_dataset(&split, Path::new(""), &cfg, &dir).expect("written");
    assert_eq!(w.split_file, dir.join("four/four.json.gz"));
    assert_eq!(w.episodes, 4);
    let top = read_gz(&w.split_file);
    assert_eq!(top["episodes"].as_array().map(Vec::len), Some(0));
    let ids = &top["category_to_task_category_id"];
    assert_eq!(ids["chair"], 0);
    assert_eq!(ids["sofa"], 5);
    assert_eq!(top["category_to_scene_annotation_category_id"], *ids);
    let mut seen = 0;
    let mut views_total = 0;
    for e in &split.episodes {
        let id = topvnav_sim::habitat_dataset::scene_id(&e.scene, Path::new(""));
        let stem = id.rsplit('/').next().expect("a name");
        let content = read_gz(&dir.join("four/content").join(format!("{stem}.json.gz")));
        let ep = content["episodes"]
            .as_array()
            .and_then(|v| v.iter().find(|x| x["episode_id"] == e.id.as_str()))
            .expect("the episode is in its house's file");
        seen += 1;
        assert_eq!(ep["scene_id"], id.as_str());
        assert_eq!(scene_of_id(&id).as_ref(), Some(&e.scene));
        // Our (x, y) is Habitat's [x, 0, −y]; the heading rides along exactly.
        let p = &ep["start_position"];
        assert_eq!(
            (p[0].as_f64(), p[1].as_f64(), p[2].as_f64()),
            (Some(e.start.position.x), Some(0.0), Some(-e.start.position.y))
        );
        assert_eq!(ep["info"]["start_heading"].as_f64(), Some(e.start.heading));
        let q = &ep["start_rotation"];
        // The yaw heading − 90° about +y (a quaternion and its negation are the same rotation).
        let yaw = e.start.heading - std::f64::consts::FRAC_PI_2;
        let (qy, qw) = (q[1].as_f64().unwrap_or(9.0), q[3].as_f64().unwrap_or(9.0));
        let same = |s: f64| (qy - s * (yaw / 2.0).sin()).abs() < 1e-12 && (qw - s * (yaw / 2.0).cos()).abs() < 1e-12;
        assert!(same(1.0) || same(-1.0), "{q} for heading {}", e.start.heading);
        assert_eq!((q[0].as_f64(), q[2].as_f64()), (Some(0.0), Some(0.0)));
        assert_eq!(ep["object_category"], e.goal.name());
        // The goals: one per instance; their view points are exactly the goal region's cells.
        let goals = &content["goals_by_category"][format!("{stem}_{}", e.goal.name())];
        let house = House::new(e.scene.load(Path::new("")).expect("house"), &cfg.body);
        let region = GoalRegion::new(&house.world, &house.grid, e.goal, &cfg.success, cfg.sensors.camera_height);
        let goals = goals.as_array().expect("goals");
        assert_eq!(goals.len(), region.objects.len());
        let mut views: Vec<(i64, i64)> = goals
            .iter()
            .flat_map(|g| g["view_points"].as_array().into_iter().flatten())
            .map(|v| {
                let p = &v["agent_state"]["position"];
                let (x, z) = (p[0].as_f64().unwrap_or(f64::NAN), p[2].as_f64().unwrap_or(f64::NAN));
                let c = house.grid.cell_of(topvnav_core::WorldPoint::new(x, -z)).expect("on the grid");
                assert!(house.grid.is_navigable(c));
                (i64::from(c.x), i64::from(c.y))
            })
            .collect();
        views.sort_unstable();
        let mut cells: Vec<(i64, i64)> = region.cells().iter().map(|c| (i64::from(c.x), i64::from(c.y))).collect();
        cells.sort_unstable();
        assert_eq!(views, cells);
        views_total += cells.len();
        for g in goals {
            assert_eq!(g["object_category"], e.goal.name());
            assert!(region.instance_ids.contains(&(g["object_id"].as_u64().unwrap_or(0) as u32)));
        }
    }
    assert_eq!(seen, 4);
    assert!(views_total > 1000, "{views_total} view points");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_that_cannot_be_written_is_named() {
    let mut split = Split::named_or_file("val-mini").expect("built-in split");
    split.episodes.truncate(1);
    let file = std::env::temp_dir().join(format!("topvnav-habitat-not-a-dir-{}", std::process::id()));
    std::fs::write(&file, "a file").expect("temp file");
    let err =
        write_habitat_dataset(&split, Path::new(""), &SimConfig::default(), &file).expect_err("a file is no folder");
    assert!(matches!(err, HabitatDatasetError::Io { .. }));
    assert!(err.to_string().contains(&file.display().to_string()), "{err}");
    let _ = std::fs::remove_file(&file);
}
