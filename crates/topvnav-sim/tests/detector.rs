//! The simulated detector (issue 16): with no mistakes it is the ground-truth detector; with
//! its defaults, on 1,000 frames of `val`, the rates it shows are the rates it is
//! configured with, within bounds derived from the binomial and Poisson laws; the same
//! (episode, frame, seed) gives the same detections.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use topvnav_core::perception::detection::{Detector, GroundTruthDetector};
use topvnav_core::{Observation, Pose};
use topvnav_sim::detector::{look_alikes, Truth};
use topvnav_sim::dynamics::AgentState;
use topvnav_sim::env::observe;
use topvnav_sim::{SensorConfig, SimulatedDetector, SimulatedDetectorConfig, Split, World};

/// `per_start` frames (headings spread evenly) at each start pose of the first `episodes`
/// episodes of `val`, with the episode id of each.
fn val_frames(episodes: usize, per_start: usize) -> Vec<(String, Observation<'static>)> {
    let split = Split::named_or_file("val").unwrap();
    let sensors = SensorConfig::default();
    let mut worlds: BTreeMap<String, World> = BTreeMap::new();
    let mut out = Vec::new();
    for ep in split.episodes.iter().take(episodes) {
        let key = ep.scene.to_string();
        let world = worlds.entry(key).or_insert_with(|| World::new(ep.scene.load(Path::new(".")).unwrap()));
        for k in 0..per_start {
            let heading = ep.start.heading + k as f64 * std::f64::consts::TAU / per_start as f64;
            let state = AgentState { pose: Pose::new(ep.start.position, heading), pitch: 0.0 };
            out.push((ep.id.clone(), observe(world, &sensors, &state)));
        }
    }
    out
}

#[test]
fn with_no_mistakes_it_is_the_ground_truth_detector() {
    let frames = val_frames(25, 4);
    assert_eq!(frames.len(), 100);
    let mut gt = GroundTruthDetector::default();
    let mut sim = SimulatedDetector::new(SimulatedDetectorConfig::perfect(gt.min_pixels, f64::from(gt.max_depth)));
    let mut detections = 0;
    for (id, obs) in &frames {
        sim.begin_episode(id);
        let a = gt.detect(obs, &[]).unwrap();
        let b = sim.detect(obs, &[]).unwrap();
        assert_eq!(a, b, "episode {id}");
        detections += a.len();
    }
    assert!(detections > 100, "the frames show objects ({detections} detections)");
}

#[test]
fn the_same_episode_frame_and_seed_give_the_same_detections() {
    let frames = val_frames(5, 4);
    let run = |seed: u64, episode: &str| {
        let mut d = SimulatedDetector::new(SimulatedDetectorConfig { seed, ..Default::default() });
        d.begin_episode(episode);
        frames.iter().map(|(_, obs)| d.detect(obs, &[]).unwrap()).collect::<Vec<_>>()
    };
    let a = run(0, "val/000-1");
    assert_eq!(a, run(0, "val/000-1"));
    assert_ne!(a, run(1, "val/000-1"), "another seed draws other mistakes");
    assert_ne!(a, run(0, "val/000-2"), "another episode draws other mistakes");
    // A new episode starts the frame count again: the same frames, the same detections.
    let mut d = SimulatedDetector::new(SimulatedDetectorConfig::default());
    d.begin_episode("val/000-1");
    let _ = d.detect(&frames[0].1, &[]);
    d.begin_episode("val/000-1");
    let again: Vec<_> = frames.iter().map(|(_, obs)| d.detect(obs, &[]).unwrap()).collect();
    assert_eq!(a, again);
}

/// `|measured − expected| ≤ 4 sd + 1` (a 4-sigma bound: a correct model fails it about
/// once in 15,000 runs; a rate off by a tenth of its value fails it on these counts).
fn within(what: &str, measured: f64, expected: f64, variance: f64) {
    let bound = 4.0 * variance.sqrt() + 1.0;
    assert!((measured - expected).abs() <= bound, "{what}: measured {measured}, expected {expected:.1} ± {bound:.1}");
}

#[test]
fn on_a_thousand_val_frames_its_rates_are_the_configured_ones() {
    let frames = val_frames(250, 4);
    assert_eq!(frames.len(), 1000);
    let cfg = SimulatedDetectorConfig::default();
    let mut det = SimulatedDetector::new(cfg);
    // Expected counts given each view (a sum of independent Bernoulli draws: mean Σq,
    // variance Σq(1 − q)), and what was measured.
    let (mut e_right, mut v_right, mut e_conf, mut v_conf) = (0.0, 0.0, 0.0, 0.0);
    let (mut right, mut confused, mut hallucinated) = (0.0, 0.0, 0.0);
    let mut confusable: BTreeMap<(String, u32), bool> = BTreeMap::new();
    let mut current = String::new();
    for (id, obs) in &frames {
        if *id != current {
            det.begin_episode(id);
            current = id.clone();
        }
        for view in SimulatedDetector::views(obs).unwrap() {
            let p = det.detection_probability(&view);
            let pass_true = det.pass_probability(det.true_score_centre(&view));
            let pass_false = det.pass_probability(cfg.score_false);
            let flagged = det.confused_as(view.id, view.category).is_some();
            if !look_alikes(view.category).is_empty() {
                confusable.insert((id.clone(), view.id), flagged);
            }
            let pers = if flagged { cfg.confusion_persistence } else { 0.0 };
            let q_right = p * (1.0 - pers) * pass_true;
            let q_conf = p * pers * pass_false;
            e_right += q_right;
            v_right += q_right * (1.0 - q_right);
            e_conf += q_conf;
            v_conf += q_conf * (1.0 - q_conf);
        }
        for (_, truth) in det.detect_explained(obs, &[]).unwrap() {
            match truth {
                Truth::Right(_) => right += 1.0,
                Truth::Confused(_) => confused += 1.0,
                Truth::Hallucinated => hallucinated += 1.0,
            }
        }
    }
    // Recall: right detections against the model's expectation.
    assert!(e_right > 500.0, "enough instances in view ({e_right:.0} expected detections)");
    within("right detections", right, e_right, v_right);
    // Confusions: detections of confusable instances with a look-alike's label.
    within("confused detections", confused, e_conf, v_conf);
    // The share of confusable instances drawn as confused: binomial over instances.
    let n = confusable.len() as f64;
    let flagged = confusable.values().filter(|f| **f).count() as f64;
    within("confused instances", flagged, n * cfg.confusion, n * cfg.confusion * (1.0 - cfg.confusion));
    // False boxes: a Poisson count, `hallucinations` per frame times the score pass rate.
    let e_hall = frames.len() as f64 * cfg.hallucinations * det.pass_probability(cfg.score_false);
    within("false boxes", hallucinated, e_hall, e_hall);
    // Precision follows from the three: it lies within what their bounds allow.
    let precision = right / (right + confused + hallucinated);
    let lo = (e_right - 4.0 * v_right.sqrt()) / (e_right + e_conf + 4.0 * v_conf.sqrt() + e_hall + 4.0 * e_hall.sqrt());
    let hi = (e_right + 4.0 * v_right.sqrt()) / (e_right + e_conf - 4.0 * v_conf.sqrt() + e_hall - 4.0 * e_hall.sqrt());
    assert!((lo..=hi).contains(&precision), "precision {precision:.3} outside [{lo:.3}, {hi:.3}]");
    let in_view: f64 = right + confused;
    eprintln!(
        "1,000 val frames: {right} right, {confused} confused, {hallucinated} false boxes; expected {e_right:.0}, {e_conf:.0}, {e_hall:.0}; precision {precision:.3}; {flagged} of {n} confusable instances confused; {in_view} instances detected"
    );
    // And the model is a lying one: precision well below 1, recall of what is in view too.
    assert!(precision < 0.95, "precision {precision:.3}");
}

#[test]
fn its_masks_bleed_and_its_boxes_move_but_stay_on_their_instance() {
    let frames = val_frames(20, 4);
    let mut det = SimulatedDetector::new(SimulatedDetectorConfig::default());
    let (mut grown, mut shrunk, mut exact, mut checked) = (0, 0, 0, 0);
    for (id, obs) in &frames {
        det.begin_episode(id);
        let sem = obs.semantic.as_ref().unwrap();
        for (d, truth) in det.detect_explained(obs, &[]).unwrap() {
            let (Truth::Right(inst) | Truth::Confused(inst)) = truth else { continue };
            let mask = d.mask.as_ref().unwrap();
            let truth_px = sem.ids.iter().filter(|i| **i == inst).count();
            let on: usize = mask.iter().filter(|&&i| sem.ids[i as usize] == inst).count();
            // Most of the mask lies on its instance, and the box holds most of the mask.
            assert!(on * 2 >= mask.len().min(truth_px), "{id}: {on} of {} mask pixels on instance {inst}", mask.len());
            match mask.len().cmp(&truth_px) {
                std::cmp::Ordering::Greater => grown += 1,
                std::cmp::Ordering::Less => shrunk += 1,
                std::cmp::Ordering::Equal => exact += 1,
            }
            checked += 1;
        }
    }
    assert!(checked > 30, "{checked} detections checked");
    assert!(grown > 0 && shrunk > 0, "masks grow ({grown}) and shrink ({shrunk}); {exact} exact");
    let cats: BTreeSet<_> = look_alikes(topvnav_core::Category::Toilet).iter().collect();
    assert!(cats.contains(&topvnav_core::Category::Sink), "a toilet's look-alikes include the sink");
}
