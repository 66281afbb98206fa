use super::*;
use topvnav_core::prompting::avpg::ViewExtent;
use topvnav_core::reasoning::ptd::Fusion;

/// docs/config.md, with its generated parts (the defaults block, the ranges table) made
/// anew when `TOPVNAV_BLESS_DOCS=1` (after a setting changed); the tests compare with it.
fn config_doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
    let mut doc = std::fs::read_to_string(path).unwrap();
    if std::env::var("TOPVNAV_BLESS_DOCS").is_ok_and(|v| v == "1") {
        let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
        let end = start + doc[start..].find("```").unwrap();
        doc.replace_range(start..end, &toml::to_string(&EvalConfig::default()).unwrap());
        let start = doc.find("| key | least | greatest |").expect("a ranges table");
        let end = start + doc[start..].find("\n\n").unwrap_or(doc.len() - start) + 1;
        doc.replace_range(start..end, &crate::ranges::markdown_table());
        std::fs::write(path, &doc).unwrap();
    }
    doc
}

#[test]
fn the_documented_default_configuration_is_the_default() {
    let doc = config_doc();
    let start = doc.find("```toml\n").expect("docs/config.md has a toml block") + "```toml\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    // Regenerate with `TOPVNAV_BLESS_DOCS=1 cargo test -p topvnav-eval` when a setting changes.
    assert_eq!(block, toml::to_string(&EvalConfig::default()).unwrap(), "docs/config.md is stale");
}

#[test]
fn every_numeric_setting_has_a_documented_range_and_bad_numbers_are_named() {
    let defaults = serde_json::to_value(EvalConfig::default()).unwrap();
    let missing = crate::ranges::keys_without_range(&defaults);
    assert!(missing.is_empty(), "{missing:?}");
    let doc = config_doc();
    let table = crate::ranges::markdown_table();
    assert!(doc.contains(&table), "docs/config.md lacks the ranges table:\n{table}");
    let files = topvnav_files::markdown_table();
    assert!(doc.contains(&files), "docs/config.md lacks the file limits table:\n{files}");
    EvalConfig::default().validate().unwrap();
    for (text, key) in [
        ("[reasoner.openai]\ntimeout_s = inf\n", "reasoner.openai.timeout_s"),
        ("[reasoner.openai]\ntimeout_s = 1e20\n", "reasoner.openai.timeout_s"),
        ("[reasoner.openai]\nretries = 20\n", "reasoner.openai.retries"),
        ("[reasoner.prior]\ntried_weight = 2\n", "reasoner.prior.tried_weight"),
        ("[detector.http]\nmax_polygon_vertices = 1e7\n", "detector.http.max_polygon_vertices"),
        ("[topvnav.avpg]\nwidth = 0\n", "topvnav.avpg.width"),
        ("[topvnav.avpg]\nfont_px = 1e9\n", "topvnav.avpg.font_px"),
        ("[sim.sensors]\nmin_depth = 4.0\nmax_depth = 2.0\n", "sim.sensors.min_depth"),
        ("[sim.sensors]\nwidth = 100000\n", "sim.sensors.width"),
        ("[sim.sensors]\nhfov_deg = 180\n", "sim.sensors.hfov_deg"),
        ("[sim.sensors]\nhfov_deg = nan\n", "sim.sensors.hfov_deg"),
        ("[agent.map]\nsize = 1000000\n", "agent.map.size"),
        ("[agent.map]\ncells_per_meter = 0\n", "agent.map.cells_per_meter"),
        ("[topvnav.fusion]\nbeta = 2\n", "topvnav.fusion.beta"),
        ("[topvnav.fusion]\ndefault_sigma = 0\n", "topvnav.fusion.default_sigma"),
        ("[sim.body]\nradius = -0.1\n", "sim.body.radius"),
        ("[sim.body]\nforward_step = 0\n", "sim.body.forward_step"),
        ("[agent.planner]\nsqueeze_radius = 0.3\n", "agent.planner.squeeze_radius"),
    ] {
        let e = EvalConfig::from_toml(text, "c.toml").unwrap_err().to_string();
        assert!(e.starts_with(&format!("c.toml: {key}: ")), "{text}: {e}");
    }
    // Numbers the TOML parser itself refuses are named by the key they stand at.
    for (text, says) in [
        (
            "[reasoner.openai]\nretries = 99999999999999999999\n",
            "c.toml: reasoner.openai.retries (line 2): number too large",
        ),
        ("# a comment\n[sim.body]\nradius = 0.2\nmax_steps = 1e400\n", "c.toml: sim.body.max_steps (line 4): "),
        ("[[x]]\n", "c.toml: x: "),
    ] {
        let e = EvalConfig::from_toml(text, "c.toml").unwrap_err().to_string();
        assert!(e.starts_with(says), "{text}: {e}");
    }
    // β's range is the one table's: a negative β and one above 1 are both refused.
    for beta in ["-0.1", "1.5"] {
        let e = EvalConfig::from_toml(&format!("[topvnav.fusion]\nbeta = {beta}\n"), "c.toml").unwrap_err().to_string();
        assert!(e.starts_with("c.toml: topvnav.fusion.beta: ") && e.contains("outside the range 0 to 1"), "{e}");
    }
}

#[test]
fn the_model_clients_request_settings_read_from_a_file_and_bad_ones_are_named() {
    use topvnav_mllm::{Structured, Temperature, TokenLimitField};
    let c = EvalConfig::default().reasoner.openai;
    assert_eq!(
        (c.temperature, c.token_limit_field, c.structured, c.preflight),
        (Temperature::Value(0.0), TokenLimitField::MaxTokens, Structured::JsonSchema, true)
    );
    let text = "[reasoner.openai]\ntemperature = \"default\"\ntoken_limit_field = \"max_completion_tokens\"\nstructured = \"off\"\npreflight = false\n";
    let c = EvalConfig::from_toml(text, "c.toml").unwrap().reasoner.openai;
    assert_eq!(
        (c.temperature, c.token_limit_field, c.structured, c.preflight),
        (Temperature::Default, TokenLimitField::MaxCompletionTokens, Structured::Off, false)
    );
    // "default" survives a round trip through config.toml (what a resumed run compares).
    let mut cfg = EvalConfig::default();
    cfg.reasoner.openai.temperature = Temperature::Default;
    assert_eq!(EvalConfig::from_toml(&toml::to_string(&cfg).unwrap(), "c.toml").unwrap(), cfg);
    assert_eq!(
        EvalConfig::from_toml("[reasoner.openai]\ntemperature = 0.7\n", "c.toml").unwrap().reasoner.openai.temperature,
        Temperature::Value(0.7)
    );
    for (text, says) in [
        ("[reasoner.openai]\ntemperature = \"warm\"\n", "reasoner.openai.temperature"),
        ("[reasoner.openai]\ntemperature = 3.0\n", "reasoner.openai.temperature"),
        ("[reasoner.openai]\ntoken_limit_field = \"tokens\"\n", "reasoner.openai.token_limit_field"),
        ("[reasoner.openai]\nstructured = \"json\"\n", "reasoner.openai.structured"),
    ] {
        let e = EvalConfig::from_toml(text, "c.toml").unwrap_err().to_string();
        assert!(e.contains(says), "{text}: {e}");
    }
}

#[test]
fn the_first_difference_names_the_key_and_both_values() {
    let a = EvalConfig::default();
    assert_eq!(a.first_difference(&a.clone()), None);
    let mut b = a.clone();
    b.topvnav.fusion.beta = 0.6;
    assert_eq!(a.first_difference(&b).as_deref(), Some("topvnav.fusion.beta (0.5 vs 0.6)"));
    b.reasoner.openai.model = Some("m".into());
    let d = a.first_difference(&b).unwrap();
    assert!(d.starts_with("reasoner.openai.model (unset vs "), "{d}");
}

#[test]
fn the_papers_constants_are_defaults_and_bad_keys_are_named() {
    let c = EvalConfig::default();
    assert_eq!(c.agent.map.size, 1000);
    assert_eq!(c.agent.map.cells_per_meter, 20.0);
    assert_eq!(c.topvnav.key_areas.eps, 1.3);
    assert_eq!(c.topvnav.key_areas.min_pts, 2);
    assert_eq!(c.topvnav.fusion.beta, 0.5);
    assert!(c.topvnav.dms && c.topvnav.ptd);
    assert_eq!(c.sim.success.view_distance, 1.0);
    let e = EvalConfig::from_toml("[topvnav.fusion]\nbeta = 0.6\nbetta = 1\n", "c.toml").unwrap_err().to_string();
    assert!(e.contains("c.toml") && e.contains("topvnav.fusion") && e.contains("betta"), "{e}");
    let e = EvalConfig::from_toml("[agent]\ndecision_interval = \"often\"\n", "c.toml").unwrap_err().to_string();
    assert!(e.contains("agent.decision_interval"), "{e}");
    let ok = EvalConfig::from_toml("[topvnav]\ndms = false\n[topvnav.fusion]\nmode = \"max\"\n", "c.toml").unwrap();
    assert!(!ok.topvnav.dms);
    assert_eq!(ok.topvnav.fusion.mode, Fusion::Max);
    let mut p = EvalConfig::default();
    for preset in PRESETS {
        p.apply_preset(preset.name).unwrap();
    }
    let e = p.apply_preset("paper,nope").unwrap_err().to_string();
    assert!(e.contains("nope") && e.contains("no-grid"), "{e}");
}

#[test]
fn the_paper_preset_sets_the_papers_setup_and_nothing_else() {
    let full = EvalConfig::default();
    let mut paper = EvalConfig::default();
    paper.apply_preset("paper").unwrap();
    let t = &paper.topvnav;
    assert_eq!(t.avpg.view, ViewExtent::Full);
    assert!(t.dms && t.ptd && !t.fused_query && !t.key_areas.lone_frontiers);
    assert_eq!(t.fusion.mode, Fusion::Gaussian);
    assert_eq!(
        (t.fusion.max_sigma, t.min_goal_distance, t.visited_radius, t.frontier_reach, t.commitment),
        (0.0, 0.0, 0.0, 0.0, 0.0)
    );
    assert_eq!((t.explore_below, t.path_scale), (0.0, 0.0));
    assert_eq!((paper.reasoner.prior.tried_radius, paper.reasoner.prior.full_frontier), (0.0, 0.0));
    assert!(!t.key_areas.frontier_fallback);
    let a = &paper.agent;
    assert_eq!((a.min_frontier_cells, a.confirm_observations), (1, 1));
    assert_eq!(a.confirm, topvnav_core::acting::confirm::GoalCheck::off());
    // Each of those differs from the default (else the preset would claim a change it
    // does not make), and everything else is the default.
    let d = &full.topvnav;
    assert_eq!(d.avpg.view, ViewExtent::Explored);
    assert!(d.fused_query && d.key_areas.lone_frontiers);
    assert!(d.fusion.max_sigma > 0.0 && d.min_goal_distance > 0.0 && d.visited_radius > 0.0 && d.commitment > 0.0);
    assert!(full.reasoner.prior.tried_radius > 0.0);
    assert!(d.key_areas.frontier_fallback && full.agent.min_frontier_cells > 1 && full.agent.confirm_observations > 1);
    assert_ne!(full.agent.confirm, a.confirm);
    let mut back = paper.clone();
    let (bt, r) = (&mut back.topvnav, &mut back.reasoner);
    bt.avpg.view = d.avpg.view;
    bt.fused_query = d.fused_query;
    bt.fusion.max_sigma = d.fusion.max_sigma;
    bt.min_goal_distance = d.min_goal_distance;
    bt.visited_radius = d.visited_radius;
    bt.commitment = d.commitment;
    bt.key_areas.lone_frontiers = d.key_areas.lone_frontiers;
    r.prior.tried_radius = full.reasoner.prior.tried_radius;
    r.prior.full_frontier = full.reasoner.prior.full_frontier;
    bt.key_areas.frontier_fallback = d.key_areas.frontier_fallback;
    back.agent.min_frontier_cells = full.agent.min_frontier_cells;
    back.agent.confirm_observations = full.agent.confirm_observations;
    back.agent.confirm = full.agent.confirm;
    assert_eq!(back, full);
    // Presets compose left to right.
    let mut both = EvalConfig::default();
    both.apply_preset("paper, no-grid,max-fusion").unwrap();
    assert!(!both.topvnav.avpg.grid && both.topvnav.avpg.view == ViewExtent::Full);
    assert_eq!(both.topvnav.fusion.mode, Fusion::Max);
}

/// Every setting of a configuration with its value, by dotted key (`topvnav.fusion.max_sigma`).
fn flat(c: &EvalConfig) -> std::collections::BTreeMap<String, String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    walk(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v, out);
                }
            }
            v => {
                out.insert(prefix.to_string(), v.to_string());
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk("", &toml::Value::try_from(c).unwrap(), &mut out);
    out
}

#[test]
fn every_setting_the_paper_preset_changes_or_keeps_against_the_paper_has_a_row_in_deviations_md() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/deviations.md")).unwrap();
    let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with('|')).collect();
    // A row names the key as `[section] name` (several names of one section may share it).
    let has_row = |key: &str| {
        let (section, name) = key.rsplit_once('.').unwrap_or(("", key));
        rows.iter().any(|r| r.contains(&format!("[{section}]")) && r.contains(name))
    };
    let defaults = flat(&EvalConfig::default());
    let mut paper = EvalConfig::default();
    paper.apply_preset("paper").unwrap();
    let changed: Vec<&String> = flat(&paper)
        .into_iter()
        .filter(|(k, v)| defaults.get(k) != Some(v))
        .map(|(k, _)| defaults.keys().find(|d| **d == k).unwrap())
        .collect();
    assert!(changed.len() >= 17, "the preset changes {} settings: {changed:?}", changed.len());
    let missing: Vec<&str> = changed.iter().map(|k| k.as_str()).filter(|k| !has_row(k)).collect();
    assert!(missing.is_empty(), "settings the paper preset changes with no row in docs/deviations.md: {missing:?}");
    for k in super::presets::PAPER_KEEPS {
        assert!(defaults.contains_key(*k), "PAPER_KEEPS names {k}, which is no setting");
        assert!(!changed.iter().any(|c| c == k), "PAPER_KEEPS names {k}, which the preset changes");
        assert!(has_row(k), "the paper preset keeps {k} with no row in docs/deviations.md");
    }
}

/// Each file of `results/rules/` (the per-rule measurements of docs/deviations.md) sets one
/// rule of the defaults (or two that act only together) to what `--preset paper` sets it to,
/// and together they cover every
/// decision rule the preset changes (not the image settings, which the built-in reasoner that
/// measured them cannot see).
#[test]
fn every_rule_file_of_the_results_sets_what_the_paper_preset_sets() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../results/rules"));
    let defaults = flat(&EvalConfig::default());
    let mut paper = EvalConfig::default();
    paper.apply_preset("paper").unwrap();
    let paper = flat(&paper);
    let mut covered = std::collections::BTreeSet::new();
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in &files {
        let c = EvalConfig::load(f).unwrap();
        let changed: Vec<(String, String)> = flat(&c).into_iter().filter(|(k, v)| defaults.get(k) != Some(v)).collect();
        assert!(!changed.is_empty(), "{} changes nothing", f.display());
        for (k, v) in changed {
            assert_eq!(paper.get(&k), Some(&v), "{} sets {k} = {v}, the paper preset does not", f.display());
            covered.insert(k);
        }
    }
    let image_only =
        |k: &str| k.starts_with("topvnav.avpg.") || k.starts_with("topvnav.dms.") || k == "topvnav.fused_query";
    let uncovered: Vec<&String> = paper
        .iter()
        .filter(|(k, v)| defaults.get(*k) != Some(*v) && !image_only(k) && !covered.contains(*k))
        .map(|(k, _)| k)
        .collect();
    assert!(uncovered.is_empty(), "the paper preset changes {uncovered:?}, which no file of results/rules/ measures");
    assert!(files.len() >= 10, "{} rule files", files.len());
}

#[test]
fn keys_of_earlier_versions_are_read_as_what_they_became_and_named() {
    // A configuration as `OUT/config.toml` was written before the body, the clients' and
    // the prior's settings and PTD's fusion mode moved.
    let old = "[sim.agent]\nradius = 0.2\nturn_deg = 15.0\nmax_steps = 300\n\
               [agent]\nmax_steps = 300\n[agent.map]\nmax_depth = 4.99\n[agent.objects]\nmax_depth = 4.99\n\
               [agent.planner]\nagent_radius = 0.25\nturn_deg = 15.0\n\
               [topvnav.fusion]\nfusion = \"max\"\n\
               [reasoner]\nbase_url = \"http://localhost:8000/v1\"\nmodel = \"m\"\ntimeout_s = 5.0\n\
               prior_tried_radius = 0.5\nprior_knowledge = \"uniform\"\n\
               [detector]\nkind = \"http\"\nurl = \"http://localhost:8001/detect\"\nmax_detections = 7\n";
    let mut notes = Vec::new();
    let c = EvalConfig::from_toml_noting(old, "old.toml", &mut notes).unwrap();
    assert_eq!((c.sim.body.radius, c.sim.body.turn_deg, c.sim.body.max_steps), (0.2, 15.0, 300));
    assert!((c.agent.planner.radius_margin - 0.05).abs() < 1e-12, "{}", c.agent.planner.radius_margin);
    assert_eq!(c.topvnav.fusion.mode, Fusion::Max);
    assert_eq!(c.reasoner.openai.base_url.as_deref(), Some("http://localhost:8000/v1"));
    assert_eq!((c.reasoner.openai.model.as_deref(), c.reasoner.openai.timeout_s), (Some("m"), 5.0));
    assert_eq!((c.reasoner.prior.tried_radius, c.reasoner.prior.uniform), (0.5, true));
    assert_eq!(
        (c.detector.http.url.as_deref(), c.detector.http.max_detections),
        (Some("http://localhost:8001/detect"), 7)
    );
    // Each old key is named once, with what to write instead.
    for says in [
        "sim.agent is now sim.body",
        "topvnav.fusion.fusion is now topvnav.fusion.mode",
        "reasoner.timeout_s is now reasoner.openai.timeout_s",
        "detector.url is now detector.http.url",
        "reasoner.prior_knowledge = \"uniform\" is now reasoner.prior.uniform = true",
        "agent.planner.agent_radius = 0.25 is now agent.planner.radius_margin = 0.05",
        "agent.max_steps is no longer a setting",
        "agent.planner.turn_deg is no longer a setting",
        "agent.map.max_depth is no longer a setting",
        "agent.objects.max_depth is no longer a setting",
    ] {
        assert_eq!(notes.iter().filter(|n| n.starts_with(says)).count(), 1, "{says}: {notes:#?}");
    }
    // The same settings written today load without a note, into the same configuration.
    let mut again = Vec::new();
    let today = EvalConfig::from_toml_noting(&toml::to_string(&c).unwrap(), "new.toml", &mut again).unwrap();
    assert!(again.is_empty(), "{again:?}");
    assert_eq!(today, c);
    // An old key beside its new one is refused, naming both.
    let e = EvalConfig::from_toml("[sim.agent]\nradius = 0.2\n[sim.body]\nradius = 0.3\n", "c.toml").unwrap_err();
    assert!(e.to_string().contains("both sim.agent and sim.body are given"), "{e}");
    // A planning radius below the body's was refused before and still is.
    let e = EvalConfig::from_toml("[agent.planner]\nagent_radius = 0.1\n", "c.toml").unwrap_err();
    assert!(
        e.to_string().contains("c.toml: agent.planner.agent_radius: 0.1 is smaller than the body's radius 0.18"),
        "{e}"
    );
}

#[test]
fn the_agent_plans_with_the_simulators_body() {
    // One body: the planner keeps its radius (plus the margin), the policy turns by its turn.
    let mut c = EvalConfig::default();
    c.sim.body.radius = 0.25;
    c.sim.body.turn_deg = 15.0;
    c.agent.planner.radius_margin = 0.05;
    let planner = topvnav_core::planning::Planner::for_body(c.agent.planner, &c.sim.body);
    assert!((planner.radius - 0.30).abs() < 1e-12);
    let policy = topvnav_core::acting::policy::LocalPolicy::new(&c.agent.planner, &c.sim.body);
    assert!((policy.turn - 15f64.to_radians()).abs() < 1e-12);
}
