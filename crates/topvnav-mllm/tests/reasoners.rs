//! The reasoners against a real HTTP server on 127.0.0.1, the prior reasoner's commonsense,
//! the cache, and the parser under arbitrary input.

use base64::Engine;
use proptest::prelude::*;
use std::time::Duration;
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions, Layout};
use topvnav_core::prompting::key_area::{KeyArea, Member};
use topvnav_core::reasoning::reasoner::{Reasoner, ReasonerError};
use topvnav_core::{Category, Pose, RgbImage, WorldPoint};
use topvnav_mllm::parse::{parse_point, parse_scores, Bounds};
use topvnav_mllm::{AnswerForm, CacheMode, OpenAiConfig, OpenAiReasoner, PriorReasoner, Prompts, WithFallback};
use topvnav_testkit::{Reply, Server as Loopback};

mod common;
use common::{fixture, object, query, Fixture, H};

/// The loopback server of topvnav-testkit, answering `(status, body, delay)` in turn; the
/// request bodies are recorded.
struct Server {
    url: String,
    inner: Loopback,
}

fn chat(content: &str) -> String {
    Reply::chat(content).body
}

fn serve(script: Vec<(u16, String, Duration)>) -> Server {
    let inner = Loopback::scripted(script.into_iter().map(|(s, b, d)| Reply::status(s, b).after(d)).collect());
    Server { url: inner.url("/v1"), inner }
}

fn client(url: &str) -> OpenAiReasoner {
    let mut cfg = OpenAiConfig::new(url, "qwen2.5-vl-7b-instruct");
    cfg.timeout_s = 0.8;
    cfg.backoff_s = 0.01;
    cfg.retries = 2;
    OpenAiReasoner::new(cfg, Prompts::default())
}

#[test]
fn the_request_carries_model_prompt_and_a_decodable_png() {
    let f = fixture();
    let s = serve(vec![(200, chat("The bathroom is east. {\"target\": [27.0, 25.5]}"), Duration::ZERO)]);
    let mut cfg = OpenAiConfig::new(&s.url, "qwen2.5-vl-7b-instruct");
    cfg.max_image_side = 512;
    let mut r = OpenAiReasoner::new(cfg, Prompts::default());
    let reply = r.predict_target(&query(&f, Category::Toilet, H)).unwrap();
    // Map coordinates (27.0, 25.5) are world (2.0, 0.5): the map's origin is (−25, −25).
    assert!(reply.answer.target.distance(WorldPoint::new(2.0, 0.5)) < 1e-9, "{:?}", reply.answer.target);
    let body: serde_json::Value = serde_json::from_str(&s.inner.bodies()[0]).unwrap();
    assert_eq!(body["model"], "qwen2.5-vl-7b-instruct");
    let text = body["messages"][1]["content"][0]["text"].as_str().unwrap();
    assert!(text.contains("looking for a toilet"), "{text}");
    assert!(text.contains("x from"), "the prompt states the image's range");
    let url = body["messages"][1]["content"][1]["image_url"]["url"].as_str().unwrap();
    let b64 = url.strip_prefix("data:image/png;base64,").unwrap();
    let png = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
    let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png).unwrap();
    // 1000 × 1000 capped to 512 on the longer side.
    assert_eq!((img.width(), img.height()), (512, 512));
}

#[test]
fn canned_replies_in_every_format_become_world_points_and_scores() {
    let f = fixture();
    let replies = [
        "```json\n{\"center\": [24.0, 26.0]}\n```",
        "Looking at the layout... the region around (26.0, 24.5) is crowded.",
        "{\"center\": {\"x\": \"25.5\", \"y\": \"25.5\"}}",
    ];
    let want = [WorldPoint::new(-1.0, 1.0), WorldPoint::new(1.0, -0.5), WorldPoint::new(0.5, 0.5)];
    let s = serve(replies.iter().map(|r| (200, chat(r), Duration::ZERO)).collect());
    let mut r = client(&s.url);
    for w in want {
        let got = r.select_region(&query(&f, Category::Bed, H)).unwrap().answer.center;
        assert!(got.distance(w) < 1e-9, "{got:?} vs {w:?}");
    }
    let s = serve(vec![(
        200,
        chat("Area 1 is a bathroom. {\"scores\": {\"1\": \"9\", \"2\": 1, \"7\": 5}}"),
        Duration::ZERO,
    )]);
    let reply = client(&s.url).score_markers(&query(&f, Category::Toilet, H)).unwrap();
    assert_eq!(reply.answer.scores, vec![(1, 1.0), (2, 1.0 / 9.0)]);
    assert!(reply.rejected.iter().any(|n| n.contains("marker 7")), "{:?}", reply.rejected);
}

#[test]
fn a_server_error_is_retried_and_the_second_answer_used() {
    let f = fixture();
    let s = serve(vec![
        (500, "{\"error\": \"overloaded\"}".into(), Duration::ZERO),
        (200, chat("{\"target\": [26, 26]}"), Duration::ZERO),
    ]);
    let mut r = client(&s.url);
    let got = r.predict_target(&query(&f, Category::Toilet, H)).unwrap();
    assert!(got.answer.target.distance(WorldPoint::new(1.0, 1.0)) < 1e-9);
    assert_eq!(s.inner.bodies().len(), 2);
    assert_eq!(r.requests, 2);
}

#[test]
fn a_server_that_never_answers_times_out() {
    let f = fixture();
    let s = serve(vec![(200, chat("{}"), Duration::from_secs(5)); 3]);
    let mut cfg = OpenAiConfig::new(&s.url, "m");
    cfg.timeout_s = 0.3;
    cfg.retries = 0;
    let mut r = OpenAiReasoner::new(cfg, Prompts::default());
    assert_eq!(r.predict_target(&query(&f, Category::Toilet, H)).unwrap_err(), ReasonerError::Timeout);
}

#[test]
fn a_garbage_reply_falls_back_to_the_prior_and_is_counted() {
    let f = fixture();
    let s = serve(vec![
        (200, chat("I am not sure what a toilet is."), Duration::ZERO),
        (404, "nope".into(), Duration::ZERO),
    ]);
    let mut r = WithFallback::new(Box::new(client(&s.url)));
    let q = query(&f, Category::Toilet, H);
    let target = r.predict_target(&q).unwrap();
    // The prior's answer: beyond the frontier of the sink's area, east.
    assert!(target.answer.target.x > 2.5, "{:?}", target.answer.target);
    assert_eq!(r.fallbacks.get("unusable_reply"), Some(&1));
    let _ = r.select_region(&q).unwrap();
    assert_eq!(r.fallbacks.get("http_error"), Some(&1));
    assert_eq!(r.calls, 2);
}

#[test]
fn a_second_run_with_the_cache_sends_no_request() {
    let f = fixture();
    let dir = std::env::temp_dir().join(format!("topvnav-cache-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let s = serve(vec![(200, chat("{\"target\": [26, 24]}"), Duration::ZERO)]);
    let mut cfg = OpenAiConfig::new(&s.url, "m");
    cfg.cache = Some((dir.clone(), CacheMode::ReadWrite));
    let a =
        OpenAiReasoner::new(cfg.clone(), Prompts::default()).predict_target(&query(&f, Category::Toilet, H)).unwrap();
    cfg.cache = Some((dir.clone(), CacheMode::Read));
    let mut second = OpenAiReasoner::new(cfg, Prompts::default());
    let b = second.predict_target(&query(&f, Category::Toilet, H)).unwrap();
    assert_eq!(a.answer, b.answer);
    assert_eq!(second.requests, 0);
    assert_eq!(s.inner.bodies().len(), 1, "the server saw one request in all");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_text_baseline_sends_words_not_an_image() {
    let f = fixture();
    let s = serve(vec![(200, chat("{\"target\": [27, 26]}"), Duration::ZERO)]);
    let mut cfg = OpenAiConfig::new(&s.url, "m");
    cfg.reasoning = topvnav_mllm::Reasoning::Text;
    OpenAiReasoner::new(cfg, Prompts::default()).predict_target(&query(&f, Category::Toilet, H)).unwrap();
    let body: serde_json::Value = serde_json::from_str(&s.inner.bodies()[0]).unwrap();
    let content = body["messages"][1]["content"].as_str().expect("plain text content");
    assert!(content.contains("sink at (27.0, 26.0)"), "{content}");
    assert!(!content.contains("base64"));
}

#[test]
fn the_prior_prefers_the_sink_for_a_toilet_and_the_sofa_for_a_tv() {
    let f = fixture();
    let mut prior = PriorReasoner::default();
    let score = |p: &mut PriorReasoner, goal| {
        let s = p.score_markers(&query(&f, goal, H)).unwrap().answer.scores;
        (s[0].1, s[1].1)
    };
    let (sink, sofa) = score(&mut prior, Category::Toilet);
    assert!(sink > sofa + 0.1, "toilet: sink area {sink}, sofa area {sofa}");
    let (sink, sofa) = score(&mut prior, Category::TvMonitor);
    assert!(sofa > sink + 0.1, "tv: sink area {sink}, sofa area {sofa}");
    // Its target for a toilet lies beyond the sink area's frontier (east), for a tv beyond
    // the sofa's (west); the same query always gets the same answer.
    let t = prior.predict_target(&query(&f, Category::Toilet, H)).unwrap().answer.target;
    assert!(t.x > 2.9, "{t:?}");
    let t2 = prior.predict_target(&query(&f, Category::TvMonitor, H)).unwrap().answer.target;
    assert!(t2.x < -2.9, "{t2:?}");
    assert_eq!(prior.predict_target(&query(&f, Category::Toilet, H)).unwrap().answer.target, t);
    let _ = f.map.geometry;
    // Without its table the two areas (one frontier and one object each) score the same for
    // either goal: 0.5 · (0.5 + 0.5 · ½) + 0.2 · ½ = 0.475.
    let mut uniform = PriorReasoner::default();
    uniform.config.uniform = true;
    for goal in [Category::Toilet, Category::TvMonitor] {
        let (a, b) = score(&mut uniform, goal);
        assert!((a - 0.475).abs() < 1e-12 && (b - 0.475).abs() < 1e-12, "{goal}: {a} {b}");
    }
}

#[test]
fn the_priors_scores_fall_off_with_distance_as_exp_of_minus_d_over_the_scale() {
    let f = fixture();
    let mut blind = PriorReasoner::default();
    blind.config.distance_scale = 0.0;
    assert_eq!(PriorReasoner::default().config.distance_scale, 0.0, "distance-blind by default");
    let mut near = PriorReasoner::default();
    near.config.distance_scale = 12.0;
    // The agent stands 1 m east of the sink's marker side of the map.
    let at = Pose::new(WorldPoint::new(3.0, 1.0), 0.0);
    let mut q = query(&f, Category::Toilet, H);
    q.context.now.pose = at;
    let s0 = blind.score_markers(&q).unwrap().answer.scores;
    let s12 = near.score_markers(&q).unwrap().answer.scores;
    for ((id, a0), (id12, a12)) in s0.iter().zip(&s12) {
        assert_eq!(id, id12);
        let m = f.markers.iter().find(|m| m.id == *id).unwrap();
        let want = a0 * (-m.centroid.distance(at.position) / 12.0).exp();
        assert!((a12 - want).abs() < 1e-12, "marker {id}: {a12} vs {want}");
        assert!(*a12 < *a0, "every marker is some way off");
    }
}

#[test]
fn the_prior_discounts_frontiers_it_already_tried() {
    let f = fixture();
    let toilet =
        |p: &mut PriorReasoner, history| p.score_markers(&query(&f, Category::Toilet, history)).unwrap().answer.scores;
    // The path passed 0.33 m from marker 1's frontier (the sink's, east) and it is still a
    // frontier: with tried_radius 1 m and weight 0.25 its share drops from 1/2 to 1/8, so
    // α = l · (0.5 + 0.5 / 8) + 0.2 / 8 instead of l · 0.75 + 0.1.
    let mut tried = PriorReasoner::default();
    tried.config.tried_radius = 1.0;
    tried.config.tried_weight = 0.25;
    let walked = [WorldPoint::new(0.0, 0.0), WorldPoint::new(2.6, 1.5)];
    let l = tried.likelihood_near(&query(&f, Category::Toilet, &walked), f.markers[0].centroid);
    assert!(l > 0.3, "the sink suggests a bathroom: {l}");
    let (before, after) = (toilet(&mut tried, H)[0].1, toilet(&mut tried, &walked)[0].1);
    assert!((before - (0.75 * l + 0.1)).abs() < 1e-9, "{before}");
    assert!((after - (0.5625 * l + 0.025)).abs() < 1e-9, "{after}");
    // Marker 2 (the sofa's, west) is untouched: no toilet evidence, 0.2 · 1/2.
    assert!((toilet(&mut tried, &walked)[1].1 - 0.1).abs() < 1e-9);
}

#[test]
fn the_priors_target_is_the_best_area_even_when_the_camera_has_seen_all_of_it() {
    let f = fixture();
    // A third area: a shower, 3.7 m from the sink's marker, with no frontier. For a toilet
    // it scores 0.5 · l (fully explored), more than the sink's area once its only frontier
    // is tried (0.5625 · l + 0.025, see above).
    let mut objects = f.objects.clone();
    objects.push(object(3, Category::Shower, 0.0, -1.5));
    let mut markers = f.markers.clone();
    markers.push(KeyArea { id: 3, centroid: WorldPoint::new(0.0, -1.5), members: vec![Member::Object(2)] });
    let walked = [WorldPoint::new(0.0, 0.0), WorldPoint::new(2.6, 1.5)];
    let mut q = query(&f, Category::Toilet, &walked);
    q.context.now.objects = &objects;
    q.context.markers = &markers;
    let mut prior = PriorReasoner::default();
    let s = prior.score_markers(&q).unwrap().answer.scores;
    assert!(s[2].1 > s[0].1 && s[0].1 > s[1].1, "shower > sink > sofa: {s:?}");
    // The target is the shower area's centre: the detector may have missed a toilet behind
    // the shower, and its centre is a closer second look (on val: SR 88.2% against 87.4%
    // when the target went beyond the best area that still had a frontier).
    let t = prior.predict_target(&q).unwrap().answer.target;
    assert_eq!(t, WorldPoint::new(0.0, -1.5));
    // Without the shower, the sink's area is the best, and the target lies 1 m past its
    // frontier (2.9, 1.5), away from the walked centre (1.3, 0.75).
    let t = prior.predict_target(&query(&f, Category::Toilet, &walked)).unwrap().answer.target;
    let fm = f.frontiers[0].midpoint_world;
    let away = fm - WorldPoint::new(1.3, 0.75);
    assert!(t.distance(fm + away * (1.0 / away.norm())) < 1e-9, "{t:?}");
}

#[test]
fn the_prior_counts_a_short_frontier_in_proportion_to_its_length() {
    let f = fixture();
    // The fixture's frontiers are one cell (5 cm) long: with full_frontier = 1 m each
    // counts 0.05, so marker 1's frontier share is 0.05 / 2 and
    // α = l · (0.5 + 0.5 · 0.025) + 0.2 · 0.025 instead of l · 0.75 + 0.1.
    let mut short = PriorReasoner::default();
    short.config.full_frontier = 1.0;
    let q = query(&f, Category::Toilet, H);
    assert!((short.openness(&q, 0) - 0.05).abs() < 1e-12);
    let l = short.likelihood_near(&q, f.markers[0].centroid);
    let s = short.score_markers(&q).unwrap().answer.scores;
    assert!((s[0].1 - (0.5125 * l + 0.005)).abs() < 1e-9, "{s:?}");
    // Off (the default), it counts fully.
    assert_eq!(PriorReasoner::default().openness(&q, 0), 1.0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn the_parser_never_panics_and_never_leaves_the_bounds(text in ".{0,200}", x in -100.0f64..100.0, y in -100.0f64..100.0) {
        let b = Bounds { min: WorldPoint::new(10.0, 20.0), max: WorldPoint::new(30.0, 35.0) };
        for t in [text.clone(), format!("{text} {{\"target\": [{x}, {y}]}}"), format!("({x}, {y}) {text}")] {
            if let Ok((p, _)) = parse_point(&t, &["target"], &b) {
                prop_assert!(p.x >= b.min.x && p.x <= b.max.x && p.y >= b.min.y && p.y <= b.max.y);
            }
            if let Ok((s, _)) = parse_scores(&t, &[1, 2, 3]) {
                prop_assert!(s.iter().all(|(id, a)| [1, 2, 3].contains(id) && (0.0..=1.0).contains(a)));
            }
        }
    }
}

/// The fixture drawn with `opts` in `view` (the explored view when `None`).
fn drawn(f: &Fixture, opts: AvpgOptions, view: Option<avpg::View>) -> (RgbImage, Layout) {
    let scene = avpg::Scene {
        now: Snapshot {
            step: 0,
            pose: Pose::default(),
            map: &f.map,
            objects: &f.objects,
            frontiers: &f.frontiers,
            history: H,
        },
        markers: &f.markers,
    };
    avpg::render(&scene, view.unwrap_or_else(|| avpg::default_view(&scene, &opts)), &opts)
}

/// Every prompt about `layout`, question by question, asking for free text.
fn prompts_of(f: &Fixture, image: &RgbImage, layout: &Layout) -> Vec<String> {
    prompts_in(f, image, layout, AnswerForm::Free)
}

/// [`prompts_of`] asking for answers in `form`.
fn prompts_in(f: &Fixture, image: &RgbImage, layout: &Layout, form: AnswerForm) -> Vec<String> {
    use topvnav_mllm::prompts::Question;
    let mut q = query(f, Category::Toilet, H);
    q.image = image;
    q.layout = layout;
    [Question::SelectRegion, Question::PredictTarget, Question::ScoreMarkers, Question::TargetAndScores]
        .into_iter()
        .map(|question| Prompts::default().render(question, &q, false, form))
        .collect()
}

/// The JSON example of a prompt's last line (after "(with your …): "), parsed; what follows
/// it is not read.
fn example(prompt: &str) -> serde_json::Value {
    let last = prompt.trim_end().lines().last().unwrap();
    let at = last.find("): ").unwrap_or_else(|| panic!("no example in {last:?}")) + 3;
    let mut values = serde_json::Deserializer::from_str(&last[at..]).into_iter::<serde_json::Value>();
    values.next().unwrap_or_else(|| panic!("no JSON in {last:?}")).unwrap_or_else(|e| panic!("{e}: {last:?}"))
}

/// Every number written in `text`.
fn numbers(text: &str) -> Vec<f64> {
    text.split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|t| t.trim_matches('.').parse::<f64>().ok())
        .collect()
}

#[test]
fn prompts_say_only_what_the_image_shows() {
    let f = fixture();
    let full = AvpgOptions::default();
    // All on: the legend names every element, places are map metres (the map's origin is
    // (−25, −25): marker 1 at world (2.45, 1.25) is (27.4, 26.2) — 27.45 printed to one
    // decimal), and each example is valid JSON with the real ids.
    let (img, l) = drawn(&f, full, None);
    let ps = prompts_of(&f, &img, &l);
    for p in &ps {
        for element in ["dark grey", "green line", "yellow boxes", "orange numbered", "grid lines", "blue cells"] {
            assert!(p.contains(element), "{element} missing from:\n{p}");
        }
        assert!(!p.contains("...") && !p.contains("[grid]") && !p.contains("[no_grid]"), "{p}");
        let unfilled = p.match_indices('{').any(|(i, _)| p[i + 1..].starts_with(|c: char| c.is_ascii_lowercase()));
        assert!(!unfilled, "a placeholder left in:\n{p}");
    }
    assert!(ps[2].contains("1 at (27.4, 26.2), 2 at (22.6, 26.2)"), "{}", ps[2]);
    assert_eq!(example(&ps[2]), serde_json::json!({"scores": {"1": 0.5, "2": 0.5}}));
    let tas = example(&ps[3]);
    assert_eq!(tas["scores"], serde_json::json!({"1": 0.5, "2": 0.5}));
    assert_eq!(tas["target"].as_array().map(Vec::len), Some(2));
    // Free text begins with the JSON, so that a reply cut short has its answer already.
    for p in &ps {
        assert!(p.contains("Begin your answer with JSON") && !p.contains("\"reasoning\""), "{p}");
    }
    // Structured: one object, its reasoning first, a point as {x, y}.
    let structured = prompts_in(&f, &img, &l, AnswerForm::Structured);
    for p in &structured {
        assert!(!p.contains("Begin your answer") && !p.contains("[structured]") && !p.contains("[free]"), "{p}");
        let e = example(p);
        assert_eq!(e.as_object().unwrap().keys().next().map(String::as_str), Some("reasoning"), "{p}");
    }
    assert_eq!(example(&structured[0])["center"], serde_json::json!({"x": 25.0, "y": 25.0}));
    assert_eq!(example(&structured[2])["scores"], serde_json::json!({"1": 0.5, "2": 0.5}));
    // Each element off: its legend line goes.
    for (opts, gone) in [
        (AvpgOptions { history: false, ..full }, "green line"),
        (AvpgOptions { obstacles: false, ..full }, "dark grey"),
        (AvpgOptions { text_boxes: false, ..full }, "yellow boxes"),
        (AvpgOptions { markers: false, ..full }, "orange numbered"),
    ] {
        let (img, l) = drawn(&f, opts, None);
        for p in prompts_of(&f, &img, &l) {
            assert!(!p.contains(gone), "{gone} still in:\n{p}");
            assert!(p.contains("grid lines"), "{p}");
        }
    }
    // The grid off: no coordinate range, no position, no number that is a map coordinate
    // (they lie between 20 and 30 here); places are the image's pixels.
    let (img, l) = drawn(&f, AvpgOptions { grid: false, ..full }, None);
    for p in prompts_of(&f, &img, &l).into_iter().chain(prompts_in(&f, &img, &l, AnswerForm::Structured)) {
        assert!(!p.contains("grid lines") && !p.contains("metres") && !p.contains(" at ("), "{p}");
        for n in numbers(&p) {
            assert!([0.0, 0.5, 1.0, 2.0, 500.0, 1000.0].contains(&n), "{n} in:\n{p}");
        }
        assert!(p.contains("pixels"), "{p}");
    }
    assert!(prompts_of(&f, &img, &l)[2].contains("key areas in the image are: 1, 2."));
    // A view that shows marker 1 and not marker 2 lists only marker 1.
    let view = avpg::View { min: WorldPoint::new(1.0, 0.0), max: WorldPoint::new(3.5, 2.5) };
    let (img, l) = drawn(&f, full, Some(view));
    assert_eq!(l.markers.len(), 2, "the layout records every marker drawn");
    let ps = prompts_of(&f, &img, &l);
    assert!(ps[2].contains("are: 1 at (27.4, 26.2).") && !ps[2].contains("2 at"), "{}", ps[2]);
    assert_eq!(example(&ps[2]), serde_json::json!({"scores": {"1": 0.5}}));
}

#[test]
fn without_the_grid_places_in_answers_are_pixels_of_the_image() {
    let f = fixture();
    let (img, l) = drawn(&f, AvpgOptions { grid: false, ..AvpgOptions::default() }, None);
    let s = serve(vec![(200, chat("The bathroom is to the right. {\"target\": [750, 250]}"), Duration::ZERO)]);
    let mut r = client(&s.url);
    let mut q = query(&f, Category::Toilet, H);
    q.image = &img;
    q.layout = &l;
    let reply = r.predict_target(&q).unwrap();
    let want = l.pixel_to_world((750.0, 250.0));
    assert!(reply.answer.target.distance(want) < 1e-9, "{:?} vs {want:?}", reply.answer.target);
    // The view is 9 m across on 1000 px: 250 px right of the centre is 2.25 m east.
    assert!((want.x - (l.view.center().x + 2.25)).abs() < 1e-9, "{want:?}");
}
