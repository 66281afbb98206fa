//! Keys of earlier versions of the configuration, read as what they became: a file or an
//! `OUT/config.toml` written before a setting moved or went away still loads (so a run
//! resumes), and each old key is named in a warning that says what to write instead.

use toml::{Table, Value};

/// Keys that moved, old dotted path to new: each read as the new one.
const MOVED: &[(&str, &str)] = &[
    ("sim.agent", "sim.body"),
    ("topvnav.fusion.fusion", "topvnav.fusion.mode"),
    ("reasoner.base_url", "reasoner.openai.base_url"),
    ("reasoner.model", "reasoner.openai.model"),
    ("reasoner.api_key_env", "reasoner.openai.api_key_env"),
    ("reasoner.timeout_s", "reasoner.openai.timeout_s"),
    ("reasoner.retries", "reasoner.openai.retries"),
    ("reasoner.max_backoff_s", "reasoner.openai.max_backoff_s"),
    ("reasoner.breaker_failures", "reasoner.openai.breaker_failures"),
    ("reasoner.breaker_cooldown_s", "reasoner.openai.breaker_cooldown_s"),
    ("reasoner.max_reply_bytes", "reasoner.openai.max_reply_bytes"),
    ("reasoner.max_image_side", "reasoner.openai.max_image_side"),
    ("reasoner.temperature", "reasoner.openai.temperature"),
    ("reasoner.max_tokens", "reasoner.openai.max_tokens"),
    ("reasoner.prior_distance_scale", "reasoner.prior.distance_scale"),
    ("reasoner.prior_tried_radius", "reasoner.prior.tried_radius"),
    ("reasoner.prior_tried_weight", "reasoner.prior.tried_weight"),
    ("reasoner.prior_full_frontier", "reasoner.prior.full_frontier"),
    ("detector.url", "detector.http.url"),
    ("detector.timeout_s", "detector.http.timeout_s"),
    ("detector.min_score", "detector.http.min_score"),
    ("detector.max_detections", "detector.http.max_detections"),
    ("detector.max_mask_pixels", "detector.http.max_mask_pixels"),
    ("detector.max_reply_bytes", "detector.http.max_reply_bytes"),
    ("detector.max_polygon_vertices", "detector.http.max_polygon_vertices"),
    ("detector.breaker_failures", "detector.http.breaker_failures"),
    ("detector.breaker_cooldown_s", "detector.http.breaker_cooldown_s"),
];

/// Keys that are no longer settings, with what decides instead: read and left out.
const DROPPED: &[(&str, &str)] = &[
    ("agent.max_steps", "the body's sim.body.max_steps bounds the episode"),
    ("agent.planner.turn_deg", "the policy turns by the body's sim.body.turn_deg"),
    ("agent.map.max_depth", "the map reads the depth range of each frame"),
    ("agent.objects.max_depth", "object fusion reads the depth range of each frame"),
];

/// Takes the value at `path` out of `doc`.
fn take(doc: &mut Table, path: &str) -> Option<Value> {
    let (parents, last) = match path.rsplit_once('.') {
        Some((p, l)) => (p.split('.').collect::<Vec<_>>(), l),
        None => (Vec::new(), path),
    };
    let mut t = doc;
    for p in parents {
        t = t.get_mut(p)?.as_table_mut()?;
    }
    t.remove(last)
}

/// Whether `doc` holds a value at `path`.
fn has(doc: &Table, path: &str) -> bool {
    let mut v: Option<&Value> = None;
    let mut t = Some(doc);
    for p in path.split('.') {
        v = t.and_then(|t| t.get(p));
        t = v.and_then(Value::as_table);
    }
    v.is_some()
}

/// Puts `value` at `path` of `doc`, making the tables on the way.
fn put(doc: &mut Table, path: &str, value: Value) -> Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap_or(path);
    let mut t = doc;
    for p in parts {
        t = t
            .entry(p)
            .or_insert_with(|| Value::Table(Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{p} must be a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// Rewrites the old keys of `doc` as today's, saying so in `notes`; an error is
/// `(dotted key, what is wrong)` (an old key given beside its new one, or a value that
/// cannot be carried over).
pub(super) fn migrate(doc: &mut Table, notes: &mut Vec<String>) -> Result<(), (String, String)> {
    for &(old, new) in MOVED {
        if !has(doc, old) {
            continue;
        }
        if has(doc, new) {
            return Err((
                old.into(),
                format!("both {old} and {new} are given; {old} is the old name of {new}: keep one"),
            ));
        }
        if let Some(v) = take(doc, old) {
            put(doc, new, v).map_err(|e| (new.to_string(), e))?;
            notes.push(format!("{old} is now {new} (read as it; write {new})"));
        }
    }
    for &(old, why) in DROPPED {
        if take(doc, old).is_some() {
            notes.push(format!("{old} is no longer a setting and is left out: {why}"));
        }
    }
    if let Some(v) = take(doc, "reasoner.prior_knowledge") {
        let uniform = match v.as_str() {
            Some("uniform") => true,
            Some("commonsense") => false,
            _ => {
                return Err((
                    "reasoner.prior_knowledge".into(),
                    format!("expected \"commonsense\" or \"uniform\", found {v}"),
                ))
            }
        };
        if has(doc, "reasoner.prior.uniform") {
            return Err((
                "reasoner.prior_knowledge".into(),
                "both reasoner.prior_knowledge and reasoner.prior.uniform are given; keep reasoner.prior.uniform"
                    .into(),
            ));
        }
        put(doc, "reasoner.prior.uniform", Value::Boolean(uniform)).map_err(|e| ("reasoner.prior".into(), e))?;
        notes.push(format!("reasoner.prior_knowledge = {v} is now reasoner.prior.uniform = {uniform}"));
    }
    if let Some(v) = take(doc, "agent.planner.agent_radius") {
        let radius = v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .ok_or_else(|| ("agent.planner.agent_radius".to_string(), format!("expected a number, found {v}")))?;
        let body = match take(doc, "sim.body.radius") {
            Some(b) => {
                let r = b.as_float().or_else(|| b.as_integer().map(|i| i as f64));
                put(doc, "sim.body.radius", b).map_err(|e| ("sim.body".to_string(), e))?;
                r.unwrap_or(topvnav_core::BodyConfig::default().radius)
            }
            None => topvnav_core::BodyConfig::default().radius,
        };
        if radius < body - 1e-9 {
            return Err((
                "agent.planner.agent_radius".into(),
                format!("{radius} is smaller than the body's radius {body}: it would plan through gaps the body cannot pass"),
            ));
        }
        if has(doc, "agent.planner.radius_margin") {
            return Err((
                "agent.planner.agent_radius".into(),
                "both agent.planner.agent_radius and agent.planner.radius_margin are given; keep radius_margin".into(),
            ));
        }
        let margin = ((radius - body) * 1e9).round() / 1e9;
        put(doc, "agent.planner.radius_margin", Value::Float(margin)).map_err(|e| ("agent.planner".into(), e))?;
        notes.push(format!(
            "agent.planner.agent_radius = {radius} is now agent.planner.radius_margin = {margin} (the planner keeps the body's radius, sim.body.radius = {body}, plus the margin)"
        ));
    }
    Ok(())
}
