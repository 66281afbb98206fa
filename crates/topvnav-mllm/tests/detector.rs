//! The HTTP detector protocol against a real server on 127.0.0.1: what is sent, how
//! replies land on the agent's map, and how a slow or broken server is counted and survived.

use base64::Engine;
use std::time::Duration;
use topvnav_core::acting::agent::{Agent, AgentConfig};
use topvnav_core::perception::detection::Detector;
use topvnav_core::reasoning::decision::NearestFrontier;
use topvnav_core::{CameraPose, Category, DepthImage, Intrinsics, Observation, Pose, RgbImage, WorldPoint};
use topvnav_mllm::{HttpDetector, HttpDetectorConfig};
use topvnav_testkit::{Reply, Server};

/// A Habitat-sized frame facing +x from the origin before a flat wall 2 m away (planar
/// depth 2.0 everywhere), with a colour ramp so the PNG has content to check.
fn frame() -> Observation<'static> {
    let k = Intrinsics::habitat_objectnav();
    let mut rgb = RgbImage::new(k.width, k.height);
    for (i, px) in rgb.data.chunks_exact_mut(3).enumerate() {
        px.copy_from_slice(&[(i % 251) as u8, (i / 640 % 256) as u8, 77]);
    }
    Observation {
        rgb,
        depth: DepthImage { width: k.width, height: k.height, data: vec![2.0; k.pixels()].into(), min: 0.5, max: 5.0 },
        semantic: None,
        camera: CameraPose { pose: Pose::new(WorldPoint::new(0.0, 0.0), 0.0), height: 0.88, pitch: 0.0 },
        intrinsics: k,
    }
}

/// A chair box of 40 × 40 px around the image centre.
const CHAIR: &str = r#"{"detections": [{"category": "chair", "score": 0.93, "box": [300, 220, 340, 260]}]}"#;

fn detector(server: &Server, timeout: Duration) -> HttpDetector {
    let mut cfg = HttpDetectorConfig::new(&server.url("/detect"));
    cfg.timeout_s = timeout.as_secs_f64();
    HttpDetector::new(cfg)
}

#[test]
fn the_request_carries_a_lossless_png_and_the_categories() {
    let server = Server::scripted(vec![Reply::ok(CHAIR)]);
    let mut det = detector(&server, Duration::from_secs(5));
    let obs = frame();
    let found = det.detect(&obs, &[Category::Chair, Category::Bed]).unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!((found[0].category, found[0].bbox), (Category::Chair, [300, 220, 340, 260]));
    let body: serde_json::Value = serde_json::from_str(&server.bodies()[0]).unwrap();
    assert_eq!(body["categories"], serde_json::json!(["chair", "bed"]));
    assert_eq!((body["width"].as_u64(), body["height"].as_u64()), (Some(640), Some(480)));
    let png = base64::engine::general_purpose::STANDARD.decode(body["image"].as_str().unwrap()).unwrap();
    let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png).unwrap().to_rgb8();
    assert_eq!(img.as_raw(), &obs.rgb.data, "the PNG is the frame, pixel for pixel");
}

#[test]
fn masks_arrive_decoded() {
    // RLE over the column-major order of a 640 × 480 frame: pixels (row 10..12, col 5).
    let before = 5 * 480 + 10;
    let rle = format!(
        r#"{{"detections": [{{"category": "bed", "score": 0.8, "box": [5, 10, 6, 12], "mask": {{"rle": {{"size": [480, 640], "counts": [{before}, 2, {}]}}}}}}]}}"#,
        640 * 480 - before - 2
    );
    let poly = r#"{"detections": [{"category": "sofa", "score": 0.7, "box": [1, 1, 3, 3], "mask": {"polygon": [[1, 1], [3, 1], [3, 3], [1, 3]]}}]}"#;
    let server = Server::scripted(vec![Reply::ok(rle), Reply::ok(poly)]);
    let mut det = detector(&server, Duration::from_secs(5));
    let d = det.detect(&frame(), &[]).unwrap();
    assert_eq!(d[0].mask.as_deref(), Some(&[10 * 640 + 5, 11 * 640 + 5][..]));
    let d = det.detect(&frame(), &[]).unwrap();
    assert_eq!(d[0].mask.as_deref(), Some(&[641, 642, 1281, 1282][..]));
    // With no categories asked for, the whole vocabulary is asked.
    let body: serde_json::Value = serde_json::from_str(&server.bodies()[0]).unwrap();
    assert_eq!(body["categories"].as_array().unwrap().len(), Category::ALL.len());
}

fn agent(det: HttpDetector) -> Agent {
    Agent::new(
        AgentConfig::default(),
        topvnav_core::BodyConfig::default(),
        Category::Chair,
        Box::new(NearestFrontier),
        Box::new(det),
    )
}

#[test]
fn a_detected_chair_lands_on_the_map_two_metres_ahead() {
    let server = Server::repeating(Reply::ok(CHAIR));
    let mut a = agent(detector(&server, Duration::from_secs(5)));
    let obs = frame();
    a.act(&obs);
    a.act(&obs);
    let chairs: Vec<_> = a.objects().iter().filter(|o| o.category == Category::Chair).collect();
    assert_eq!(chairs.len(), 1, "two frames of one chair fuse into one instance");
    let c = chairs[0];
    assert!((c.centroid.x - 2.0).abs() < 0.05 && c.centroid.y.abs() < 0.05, "{:?}", c.centroid);
    assert_eq!(c.observations, 2);
    assert!(a.detector_failures.is_empty());
    assert_eq!(server.hits(), 2);
}

#[test]
fn slow_failing_and_babbling_servers_are_counted_and_survived() {
    let server = Server::scripted(vec![
        Reply::ok(CHAIR).after(Duration::from_secs(3)),
        Reply::status(503, "{\"error\": \"overloaded\"}"),
        Reply::ok("I see a chair, probably."),
        Reply::ok(CHAIR),
    ]);
    let mut a = agent(detector(&server, Duration::from_millis(300)));
    let obs = frame();
    for _ in 0..4 {
        a.act(&obs);
    }
    let f = &a.detector_failures;
    assert_eq!(
        (f.get("timeout"), f.get("http_error"), f.get("unusable_reply")),
        (Some(&1), Some(&1), Some(&1)),
        "{f:?}"
    );
    let chairs = a.objects().iter().filter(|o| o.category == Category::Chair).count();
    assert_eq!(chairs, 1, "the fourth frame's chair arrived");
    // A server that is not there at all is a transport failure.
    let mut cfg = HttpDetectorConfig::new("http://127.0.0.1:9/detect");
    cfg.timeout_s = 0.3;
    let mut dead = agent(HttpDetector::new(cfg));
    dead.act(&obs);
    assert_eq!(dead.detector_failures.get("transport"), Some(&1), "{:?}", dead.detector_failures);
}
