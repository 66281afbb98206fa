//! Scene and split files as a careless or hostile user writes them: random bytes never
//! panic the loaders, random numbers in a real scene are either accepted or named, and the
//! sizes that used to abort the process (a room at 1e300, a 10 km room, a 100,000-corner
//! room, a heading of 1e300) are rejected by field at load time.

use proptest::prelude::*;
use topvnav_sim::{Scene, Split};

const HOUSE: &str = include_str!("../../../examples/house.json");

fn scene_error(text: &str) -> String {
    Scene::from_json(text, "s.json").unwrap_err().to_string()
}

#[test]
fn sizes_that_would_abort_are_rejected_by_field() {
    let room = |pts: &str| {
        format!("{{\"name\": \"x\", \"rooms\": [{{\"type\": \"bedroom\", \"polygon\": {pts}}}], \"walls\": []}}")
    };
    let e = scene_error(&room("[[0, 0], [1e300, 0], [1e300, 1e300]]"));
    assert!(e.starts_with("s.json: rooms[0].polygon: the house would span more than 200 m"), "{e}");
    let e = scene_error(&room("[[0, 0], [10000, 0], [10000, 10000], [0, 10000]]"));
    assert!(e.contains("rooms[0].polygon") && e.contains("200 m"), "{e}");
    // 100,000 corners on a circle: refused before any quadratic check runs.
    let corners: Vec<String> = (0..100_000)
        .map(|k| {
            let a = f64::from(k) / 100_000.0 * std::f64::consts::TAU;
            format!("[{:.6}, {:.6}]", 5.0 * a.cos(), 5.0 * a.sin())
        })
        .collect();
    let e = scene_error(&room(&format!("[{}]", corners.join(","))));
    assert!(e.contains("rooms[*].polygon: 100000 entries; a scene may have at most 4000"), "{e}");
    // A wall a kilometre from every room, a 50 m door.
    let mut v: serde_json::Value = serde_json::from_str(HOUSE).unwrap();
    v["walls"][0]["to"] = serde_json::json!([1000.0, 0.0]);
    let e = scene_error(&v.to_string());
    assert!(e.contains("walls[0].to: the wall lies far outside every room"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(HOUSE).unwrap();
    v["doors"][0]["width"] = serde_json::json!(50.0);
    assert!(scene_error(&v.to_string()).contains("doors[0].width"));
    // A byte-order mark is not an error.
    assert!(Scene::from_json(&format!("\u{feff}{HOUSE}"), "s.json").is_ok());
}

#[test]
fn split_files_with_impossible_numbers_are_named() {
    let split = |start: &str, d: &str| {
        format!(
            "{{\"name\": \"s\", \"episodes\": [{{\"id\": \"e\", \"scene\": {{\"seed\": 1}}, \"start\": {start}, \"goal\": \"bed\", \"geodesic_distance\": {d}}}]}}"
        )
    };
    let ok = split("{\"position\": [1, 2], \"heading\": 3.0}", "4.0");
    assert_eq!(Split::from_json(&ok, "f.json").unwrap().episodes.len(), 1);
    for (text, field) in [
        (split("{\"position\": [1, 2], \"heading\": 1e300}", "4.0"), "episodes[0].start.heading"),
        (split("{\"position\": [1e300, 2], \"heading\": 0}", "4.0"), "episodes[0].start.position"),
        (split("{\"position\": [1, 2], \"heading\": 0}", "1e300"), "episodes[0].geodesic_distance"),
    ] {
        let e = Split::from_json(&text, "f.json").unwrap_err().to_string();
        assert!(e.starts_with(&format!("f.json: {field}: ")), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 100_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic_the_scene_or_split_loader(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = Scene::from_json(&text, "fuzz.json");
        let _ = Split::from_json(&text, "fuzz.json");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// A real scene with one number replaced by anything: accepted, or an error naming the
    /// file and a field.
    #[test]
    fn a_real_scene_with_a_wild_number_is_accepted_or_named(k in 0usize..400, x in prop_oneof![
        any::<f64>(), -1e6..1e6f64, Just(0.0), Just(-0.0), Just(1e300), Just(-1e300)
    ]) {
        let mut numbers = 0;
        let mut v: serde_json::Value = serde_json::from_str(HOUSE).unwrap();
        replace_number(&mut v, k, x, &mut numbers);
        match Scene::from_json(&v.to_string(), "wild.json") {
            Ok(s) => prop_assert!(s.validate().is_ok()),
            Err(e) => prop_assert!(e.to_string().starts_with("wild.json: "), "{e}"),
        }
    }
}

/// Replaces the `k`-th number of `v` (depth first) with `x` (as JSON writes it: non-finite
/// becomes null).
fn replace_number(v: &mut serde_json::Value, k: usize, x: f64, seen: &mut usize) {
    match v {
        serde_json::Value::Number(_) => {
            if *seen == k {
                *v = serde_json::json!(x);
            }
            *seen += 1;
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|e| replace_number(e, k, x, seen)),
        serde_json::Value::Object(o) => o.values_mut().for_each(|e| replace_number(e, k, x, seen)),
        _ => {}
    }
}

#[test]
fn a_scene_or_split_followed_by_more_text_is_refused() {
    for tail in ["\n{}garbage", "garbage", "\n{}"] {
        let e = scene_error(&format!("{HOUSE}{tail}"));
        assert!(
            e.starts_with("s.json: trailing characters at line") && e.ends_with("a scene file holds one JSON document"),
            "{e}"
        );
    }
    let split = "{\"name\": \"s\", \"episodes\": [{\"id\": \"e\", \"scene\": {\"seed\": 1}, \"start\": {\"position\": [1, 2], \"heading\": 0}, \"goal\": \"bed\", \"geodesic_distance\": 4}]}";
    assert!(Split::from_json(split, "f.json").is_ok());
    let e = Split::from_json(&format!("{split}]]garbage"), "f.json").unwrap_err().to_string();
    assert!(e.starts_with("f.json: trailing characters at line 1"), "{e}");
    // Whitespace after the document is not an error.
    assert!(Split::from_json(&format!("{split}\n\n"), "f.json").is_ok());
}
