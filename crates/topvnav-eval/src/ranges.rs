//! The range of every numeric setting, checked when a configuration is loaded: a value
//! outside its range, or not a finite number, is an error naming its key. The ranges keep
//! every allocation and every wait bounded (a 100k × 100k sensor, a map of 10⁶ cells a side,
//! a timeout of 10²⁰ s or 20 doubling retries cannot get through), and they are printed in
//! `docs/config.md` from this one table.

/// `(dotted key, least, greatest)`, both ends allowed.
pub const RANGES: &[(&str, f64, f64)] = &[
    ("sim.sensors.width", 16.0, 4096.0),
    ("sim.sensors.height", 16.0, 4096.0),
    ("sim.sensors.hfov_deg", 10.0, 170.0),
    ("sim.sensors.camera_height", 0.1, 2.5),
    ("sim.sensors.min_depth", 0.0, 10.0),
    ("sim.sensors.max_depth", 0.5, 50.0),
    ("sim.body.radius", 0.05, 1.0),
    ("sim.body.height", 0.2, 2.5),
    ("sim.body.forward_step", 0.05, 1.0),
    ("sim.body.turn_deg", 1.0, 90.0),
    ("sim.body.tilt_deg", 1.0, 90.0),
    ("sim.body.max_tilt_deg", 0.0, 90.0),
    ("sim.body.max_steps", 1.0, 100_000.0),
    ("sim.success.view_distance", 0.1, 5.0),
    ("sim.success.tolerance", 0.0, 5.0),
    ("sim.success.min_visible_pixels", 0.0, 1e7),
    ("agent.decision_interval", 1.0, 10_000.0),
    ("agent.min_frontier_cells", 1.0, 10_000.0),
    ("agent.stop_distance", 0.05, 5.0),
    ("agent.stop_reach", 0.05, 5.0),
    ("agent.confirm_observations", 1.0, 100.0),
    ("agent.collision_move", 0.0, 1.0),
    ("agent.stuck_steps", 1.0, 10_000.0),
    ("agent.stuck_distance", 0.0, 10.0),
    ("agent.initial_turns", 0.0, 1000.0),
    ("agent.search_turns", 0.0, 1000.0),
    ("agent.squeeze_steps", 0.0, 10_000.0),
    ("agent.map.size", 64.0, 4000.0),
    ("agent.map.cells_per_meter", 1.0, 100.0),
    ("agent.map.floor_height", -1.0, 1.0),
    ("agent.map.obstacle_height", 0.0, 3.0),
    ("agent.map.stride", 1.0, 64.0),
    ("agent.map.footprint_radius", 0.0, 1.0),
    ("agent.objects.fuse_distance", 0.0, 10.0),
    ("agent.objects.stride", 1.0, 1000.0),
    ("agent.objects.min_points", 1.0, 100_000.0),
    ("agent.planner.radius_margin", 0.0, 1.0),
    ("agent.planner.clearance", 0.0, 2.0),
    ("agent.planner.near_obstacle_cost", 1.0, 1000.0),
    ("agent.planner.unknown_cost", 1.0, 1000.0),
    ("agent.planner.lookahead", 0.05, 5.0),
    ("agent.planner.window_margin", 0.0, 50.0),
    ("agent.planner.squeeze_radius", 0.0, 1.0),
    ("agent.alignment.rows", 1.0, 100.0),
    ("agent.alignment.row_step", 1.0, 500.0),
    ("agent.alignment.chord_columns", 2.0, 500.0),
    ("agent.alignment.max_chord", 0.01, 10.0),
    ("agent.alignment.min_support", 0.0, 100.0),
    ("agent.alignment.min_share", 0.0, 1.0),
    ("topvnav.min_goal_distance", 0.0, 20.0),
    ("topvnav.goal_tolerance", 0.05, 5.0),
    ("topvnav.visited_radius", 0.0, 10.0),
    ("topvnav.frontier_reach", 0.0, 50.0),
    ("topvnav.commitment", 0.0, 1.0),
    ("topvnav.explore_below", 0.0, 1.0),
    ("topvnav.path_scale", 0.0, 1000.0),
    ("topvnav.avpg.width", 64.0, 4096.0),
    ("topvnav.avpg.height", 64.0, 4096.0),
    ("topvnav.avpg.margin", 0.0, 50.0),
    ("topvnav.avpg.font_px", 6.0, 72.0),
    ("topvnav.key_areas.eps", 0.05, 20.0),
    ("topvnav.key_areas.min_pts", 1.0, 1000.0),
    ("topvnav.fusion.beta", 0.0, 1.0),
    ("topvnav.fusion.default_sigma", 0.01, 100.0),
    ("topvnav.fusion.max_sigma", 0.0, 100.0),
    ("reasoner.openai.timeout_s", 0.05, 3600.0),
    ("reasoner.openai.retries", 0.0, 10.0),
    ("reasoner.openai.max_backoff_s", 0.0, 600.0),
    ("reasoner.openai.breaker_failures", 0.0, 1000.0),
    ("reasoner.openai.breaker_cooldown_s", 0.0, 3600.0),
    ("reasoner.openai.max_reply_bytes", 1024.0, 64.0 * 1024.0 * 1024.0),
    ("reasoner.openai.max_image_side", 64.0, 8192.0),
    ("reasoner.openai.temperature", 0.0, 2.0),
    ("reasoner.openai.max_tokens", 1.0, 1_000_000.0),
    ("reasoner.prior.evidence_radius", 0.0, 50.0),
    ("reasoner.prior.evidence_sigma", 0.01, 50.0),
    ("reasoner.prior.uncertainty", 0.0, 100.0),
    ("reasoner.prior.beyond", 0.0, 20.0),
    ("reasoner.prior.crowd_px", 0.0, 10_000.0),
    ("reasoner.prior.distance_scale", 0.0, 1000.0),
    ("reasoner.prior.tried_radius", 0.0, 20.0),
    ("reasoner.prior.tried_weight", 0.0, 1.0),
    ("reasoner.prior.full_frontier", 0.0, 50.0),
    ("agent.confirm.min_views", 0.0, 1000.0),
    ("agent.confirm.min_score", 0.0, 1.0),
    ("agent.confirm.max_extent", 0.0, 1000.0),
    ("agent.confirm.forget_misses", 0.0, 1000.0),
    ("agent.confirm.miss_range", 0.0, 50.0),
    ("agent.confirm.forget_below", 0.0, 1e6),
    ("agent.confirm.stop_memory", 0.0, 1000.0),
    ("detector.http.timeout_s", 0.05, 3600.0),
    ("detector.http.min_score", 0.0, 1.0),
    ("detector.http.max_detections", 1.0, 10_000.0),
    ("detector.http.max_mask_pixels", 0.0, 1e8),
    ("detector.http.max_reply_bytes", 1024.0, 256.0 * 1024.0 * 1024.0),
    ("detector.http.max_polygon_vertices", 0.0, 1e6),
    ("detector.http.breaker_failures", 0.0, 1000.0),
    ("detector.http.breaker_cooldown_s", 0.0, 3600.0),
    ("detector.ground_truth.min_pixels", 0.0, 1e7),
    ("detector.ground_truth.max_depth", 0.1, 50.0),
    // A seed is a TOML integer: at most 2^63 − 1 (TOML has no larger one).
    ("detector.simulated.seed", 0.0, i64::MAX as f64),
    ("detector.simulated.recall", 0.0, 1.0),
    ("detector.simulated.hard_recall", 0.0, 1.0),
    ("detector.simulated.half_pixels", 0.0, 1e7),
    ("detector.simulated.min_pixels", 0.0, 1e7),
    ("detector.simulated.near_range", 0.0, 50.0),
    ("detector.simulated.far_range", 0.0, 50.0),
    ("detector.simulated.far_factor", 0.0, 1.0),
    ("detector.simulated.occlusion_power", 0.0, 10.0),
    ("detector.simulated.grazing_deg", 0.0, 90.0),
    ("detector.simulated.grazing_factor", 0.0, 1.0),
    ("detector.simulated.confusion", 0.0, 1.0),
    ("detector.simulated.confusion_persistence", 0.0, 1.0),
    ("detector.simulated.hallucinations", 0.0, 50.0),
    ("detector.simulated.hallucination_min_side", 1.0, 10_000.0),
    ("detector.simulated.hallucination_max_side", 1.0, 10_000.0),
    ("detector.simulated.score_true", 0.0, 1.0),
    ("detector.simulated.score_quality_slope", 0.0, 1.0),
    ("detector.simulated.score_false", 0.0, 1.0),
    ("detector.simulated.score_spread", 0.0, 1.0),
    ("detector.simulated.min_score", 0.0, 1.0),
    ("detector.simulated.mask_morph", 0.0, 64.0),
    ("detector.simulated.box_jitter", 0.0, 1.0),
];

/// A range's end as written: TOML's largest integer exactly (a float would print 2^63).
fn show(x: f64) -> String {
    if x == i64::MAX as f64 {
        i64::MAX.to_string()
    } else {
        x.to_string()
    }
}

/// How settings must relate to each other: `(key a, key b, what a must be to b)`.
const ORDER: &[(&str, &str, &str)] = &[
    ("sim.sensors.min_depth", "sim.sensors.max_depth", "less than"),
    ("agent.map.floor_height", "agent.map.obstacle_height", "less than"),
    ("agent.planner.squeeze_radius", "sim.body.radius", "at most"),
    ("detector.simulated.near_range", "detector.simulated.far_range", "at most"),
    ("detector.simulated.hallucination_min_side", "detector.simulated.hallucination_max_side", "at most"),
];

/// The numeric leaves of `v` as `(dotted key, value)`, `None` for a value that is not a
/// finite number (JSON writes NaN and infinities as `null`).
fn leaves(v: &serde_json::Value, prefix: &str, out: &mut Vec<(String, Option<f64>)>) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                leaves(x, &key, out);
            }
        }
        serde_json::Value::Number(n) => out.push((prefix.to_string(), n.as_f64())),
        serde_json::Value::Null => out.push((prefix.to_string(), None)),
        _ => {}
    }
}

/// Checks every numeric setting of a configuration (as JSON, the form its serialiser
/// gives: NaN and infinities become `null`) against [`RANGES`] and [`ORDER`]; the error is
/// `(dotted key, what is wrong)`.
pub fn check(v: &serde_json::Value) -> Result<(), (String, String)> {
    let mut all = Vec::new();
    leaves(v, "", &mut all);
    let value = |key: &str| all.iter().find(|(k, _)| k == key).and_then(|(_, v)| *v);
    for (key, x) in &all {
        let Some(&(_, lo, hi)) = RANGES.iter().find(|(k, _, _)| k == key) else { continue };
        match x {
            Some(x) if (lo..=hi).contains(x) => {}
            Some(x) => {
                return Err((key.clone(), format!("{} is outside the range {} to {}", show(*x), show(lo), show(hi))))
            }
            None => return Err((key.clone(), format!("expected a finite number from {} to {}", show(lo), show(hi)))),
        }
    }
    for &(a, b, rel) in ORDER {
        if let (Some(x), Some(y)) = (value(a), value(b)) {
            let ok = match rel {
                "less than" => x < y,
                _ => x <= y,
            };
            if !ok {
                return Err((a.to_string(), format!("{x} must be {rel} {b} ({y})")));
            }
        }
    }
    Ok(())
}

/// Every numeric key of the configuration `v` (an unset optional setting is no number)
/// without a range: the test that keeps [`RANGES`] complete calls it on the defaults.
pub fn keys_without_range(v: &serde_json::Value) -> Vec<String> {
    let mut all = Vec::new();
    leaves(v, "", &mut all);
    all.into_iter().filter(|(k, v)| v.is_some() && !RANGES.iter().any(|(r, _, _)| r == k)).map(|(k, _)| k).collect()
}

/// The range of `key`, if it has one: what the command line checks its flags against.
pub fn range(key: &str) -> Option<(f64, f64)> {
    RANGES.iter().find(|(k, _, _)| *k == key).map(|&(_, lo, hi)| (lo, hi))
}

/// The ranges as the Markdown table of `docs/config.md`.
pub fn markdown_table() -> String {
    let mut t = String::from("| key | least | greatest |\n|---|---|---|\n");
    for (k, lo, hi) in RANGES {
        t.push_str(&format!("| `{k}` | {} | {} |\n", show(*lo), show(*hi)));
    }
    for (a, b, rel) in ORDER {
        t.push_str(&format!("| `{a}` | {rel} `{b}` | |\n"));
    }
    t
}
