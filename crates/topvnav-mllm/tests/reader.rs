//! The picture reader (`--reasoner reader`): what it reads off rendered AVPG images, that it
//! reads nothing else, and what it answers.

use topvnav_core::perception::frontier::Frontier;
use topvnav_core::perception::map::{cell_flags, MapConfig, TopViewMap};
use topvnav_core::perception::objects::ObjectInstance;
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions, Layout, View, ViewExtent};
use topvnav_core::prompting::key_area::{KeyArea, Member};
use topvnav_core::reasoning::reasoner::{Query, Reasoner, StepContext};
use topvnav_core::{Category, Pose, RgbImage, WorldPoint};
use topvnav_mllm::prompts::{Prompts, Question};
use topvnav_mllm::reader::{legibility, Reader, ReaderReasoner};

/// An explored 8 × 6 m room around the origin, with frontier cells along its east and west
/// edges.
struct Fixture {
    map: TopViewMap,
    objects: Vec<ObjectInstance>,
    frontiers: Vec<Frontier>,
    markers: Vec<KeyArea>,
    history: Vec<WorldPoint>,
}

fn fixture(objects: &[(Category, f64, f64)]) -> Fixture {
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.mark_where(|p| if p.x.abs() < 4.0 && p.y.abs() < 3.0 { cell_flags::EXPLORED | cell_flags::FREE } else { 0 });
    let g = map.geometry;
    let edge = |x: f64| {
        let cells: Vec<_> =
            (0..20).map(|k| g.cell_of(WorldPoint::new(x, -0.5 + 0.05 * f64::from(k))).unwrap()).collect();
        Frontier { midpoint: cells[10], midpoint_world: g.center(cells[10]), cells }
    };
    let frontiers = vec![edge(3.95), edge(-3.95)];
    let objects = objects
        .iter()
        .enumerate()
        .map(|(i, (c, x, y))| ObjectInstance::at_point(i as u32 + 1, *c, WorldPoint::new(*x, *y)))
        .collect();
    let markers = vec![
        KeyArea { id: 1, centroid: WorldPoint::new(3.5, 0.0), members: vec![Member::Frontier(0)] },
        KeyArea { id: 2, centroid: WorldPoint::new(-3.5, 0.0), members: vec![Member::Frontier(1)] },
    ];
    let history = vec![WorldPoint::new(0.0, -2.0), WorldPoint::new(0.0, -1.0), WorldPoint::new(0.0, 0.0)];
    Fixture { map, objects, frontiers, markers, history }
}

fn snapshot(f: &Fixture) -> Snapshot<'_> {
    Snapshot {
        step: 5,
        pose: Pose::default(),
        map: &f.map,
        objects: &f.objects,
        frontiers: &f.frontiers,
        history: &f.history,
    }
}

fn draw(f: &Fixture, opts: &AvpgOptions) -> (RgbImage, Layout) {
    let scene = avpg::Scene { now: snapshot(f), markers: &f.markers };
    avpg::render(&scene, avpg::default_view(&scene, opts), opts)
}

fn query<'a>(f: &'a Fixture, image: &'a RgbImage, layout: &'a Layout, goal: Category) -> Query<'a> {
    Query { image, layout, goal, context: StepContext { now: snapshot(f), markers: &f.markers } }
}

/// A bathroom in the east (toilet, sink), a bedroom in the west (bed, nightstand) and a
/// kitchen counter in the north, all apart.
fn house() -> Fixture {
    fixture(&[
        (Category::Toilet, 2.5, 1.5),
        (Category::Sink, 2.5, -1.5),
        (Category::Bed, -2.5, 1.5),
        (Category::Nightstand, -2.5, -1.5),
        (Category::Counter, 0.0, 2.5),
    ])
}

#[test]
fn the_reader_reads_every_label_marker_and_grid_number_of_an_uncluttered_image() {
    let f = house();
    let (img, layout) = draw(&f, &AvpgOptions::default());
    let pic = Reader::default().read_picture(&img, None);
    // Every label, exactly: the category and the box to the pixel.
    assert_eq!(pic.labels.len(), layout.text_boxes.len(), "{:?}", pic.labels);
    for b in &layout.text_boxes {
        assert!(
            pic.labels.iter().any(|l| l.category == b.category && l.rect == b.rect),
            "{b:?} not read: {:?}",
            pic.labels
        );
    }
    // Both markers, numbered, at their discs.
    assert_eq!(pic.markers.len(), 2, "{:?}", pic.markers);
    for m in &layout.markers {
        let r = pic
            .markers
            .iter()
            .find(|r| r.id == Some(m.id))
            .unwrap_or_else(|| panic!("marker {} unread: {:?}", m.id, pic.markers));
        assert!((r.pixel.0 - m.pixel.0).hypot(r.pixel.1 - m.pixel.1) <= 1.0, "{r:?} vs {m:?}");
    }
    // The grid's labels give the transform to map metres to within a centimetre.
    let axes = pic.axes.expect("grid read");
    assert!((axes.scale - layout.scale).abs() / layout.scale < 0.01, "{} vs {}", axes.scale, layout.scale);
    for p in [WorldPoint::new(0.0, 0.0), WorldPoint::new(3.0, -2.0), WorldPoint::new(-3.5, 2.5)] {
        let (x, y) = axes.to_metres(layout.world_to_pixel(p));
        let m = layout.map.to_map_coords(p);
        assert!((x - m.x).abs() < 0.03 && (y - m.y).abs() < 0.03, "{p:?}: read ({x}, {y}), drawn {m:?}");
    }
    // The robot's dot, within a pixel.
    let a = pic.agent.expect("agent seen");
    assert!((a.0 - layout.agent.0).hypot(a.1 - layout.agent.1) <= 1.0, "{a:?} vs {:?}", layout.agent);
    // The legibility the reply reports: all read.
    let reply = Reader::default().reply(&prompt(&f, &img, &layout, Question::TargetAndScores), Some(&img));
    let l = legibility(&reply, &layout);
    assert_eq!((l.labels_present, l.labels_read, l.labels_misread), (5, 5, 0), "{reply}");
    assert_eq!((l.markers_present, l.markers_read), (2, 2));
}

fn prompt(f: &Fixture, img: &RgbImage, layout: &Layout, question: Question) -> String {
    Prompts::default().render(question, &query(f, img, layout, Category::Toilet), false, topvnav_mllm::AnswerForm::Free)
}

#[test]
fn a_label_half_covered_by_another_is_not_read_and_the_top_one_is() {
    // A chair and, 0.3 m to its right, a table drawn over it (later boxes are drawn on top).
    let f = fixture(&[(Category::Chair, 0.0, 1.5), (Category::Table, 0.3, 1.5), (Category::Bed, -2.5, -1.5)]);
    let (img, layout) = draw(&f, &AvpgOptions::default());
    let [chair, table, _] = &layout.text_boxes[..] else { panic!("{:?}", layout.text_boxes) };
    let overlap = (chair.rect[2] - table.rect[0]) / (chair.rect[2] - chair.rect[0]);
    assert!((0.3..0.8).contains(&overlap), "the table covers {overlap} of the chair");
    let pic = Reader::default().read_picture(&img, None);
    let read: Vec<Category> = pic.labels.iter().map(|l| l.category).collect();
    assert!(!read.contains(&Category::Chair), "{read:?}");
    assert!(read.contains(&Category::Table) && read.contains(&Category::Bed), "{read:?}");
    // Zoomed in 4×, DMS pulls them apart and both are read.
    let scene = avpg::Scene { now: snapshot(&f), markers: &f.markers };
    let view = View::centered(WorldPoint::new(0.15, 1.5), 2.0, 2.0);
    let (zoomed, zl) = avpg::render(&scene, view, &AvpgOptions::default());
    let pic = Reader::default().read_picture(&zoomed, None);
    let read: Vec<Category> = pic.labels.iter().map(|l| l.category).collect();
    assert!(read.contains(&Category::Chair) && read.contains(&Category::Table), "{read:?} of {:?}", zl.text_boxes);
}

#[test]
fn the_reader_answers_from_the_picture_and_prompt_only() {
    let f = house();
    let (img, layout) = draw(&f, &AvpgOptions::default());
    let asked = |q: &Query| {
        let mut r = ReaderReasoner::default();
        let region = r.select_region(q).unwrap();
        let (t, s) = r.target_and_scores(q).unwrap();
        (region.raw, region.answer, t.raw, t.answer, s.answer)
    };
    let real = asked(&query(&f, &img, &layout, Category::Toilet));
    // The same image and prompt with the layout's text boxes gone, the markers' anchors
    // scrambled (what the prompt states of them kept: their ids and places) and an empty
    // step context.
    let mut blank = layout.clone();
    blank.text_boxes.clear();
    for m in &mut blank.markers {
        m.anchor = (0.0, 0.0);
    }
    let empty = Fixture { objects: vec![], frontiers: vec![], markers: vec![], history: vec![], ..house() };
    let q = Query {
        image: &img,
        layout: &blank,
        goal: Category::Toilet,
        context: StepContext { now: snapshot(&empty), markers: &[] },
    };
    assert_eq!(
        Prompts::default().render(Question::TargetAndScores, &q, false, topvnav_mllm::AnswerForm::Free),
        prompt(&f, &img, &layout, Question::TargetAndScores)
    );
    assert_eq!(asked(&q), real);
    // And it reads the commonsense off the labels: the toilet is east, by marker 1.
    let scores: std::collections::HashMap<u32, f64> = real.4.scores.iter().copied().collect();
    assert!(scores[&1] > scores[&2], "{scores:?}");
    assert!(real.3.target.x > 3.0, "{:?}", real.3.target);
}

#[test]
fn with_the_grid_off_the_reader_answers_in_pixels_and_the_prompt_names_no_coordinate() {
    let f = house();
    let opts = AvpgOptions { grid: false, view: ViewExtent::Explored, ..AvpgOptions::default() };
    let (img, layout) = draw(&f, &opts);
    let text = prompt(&f, &img, &layout, Question::PredictTarget);
    // No number in the prompt is a map coordinate (the map coordinates here are 20–30 m).
    let numbers: Vec<f64> = text
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|w| w.trim_matches('.').parse().ok())
        .collect();
    assert!(numbers.iter().all(|v| *v == 1000.0 || *v == 500.0 || *v == 0.0 || *v == 1.0), "{numbers:?} in {text}");
    let reply = Reader::default().reply(&text, Some(&img));
    let answer = topvnav_mllm::parse::find_key(&reply, &["target"]).unwrap();
    let (x, y) = (answer[0].as_f64().unwrap(), answer[1].as_f64().unwrap());
    // A pixel of the image, east of the robot (the bathroom side).
    assert!((0.0..=1000.0).contains(&x) && (0.0..=1000.0).contains(&y), "{reply}");
    assert!(x > layout.agent.0 + 100.0, "{reply}");
    assert!(reply.contains("\"units\":\"guessed\""), "{reply}");
    // Through the client, the pixel answer becomes the same place in the world.
    let mut r = ReaderReasoner::default();
    let t = r.predict_target(&query(&f, &img, &layout, Category::Toilet)).unwrap().answer.target;
    assert!(t.distance(layout.pixel_to_world((x, y))) < 1e-9);
}

#[test]
fn without_text_boxes_the_reader_knows_no_object() {
    let f = house();
    let (img, layout) = draw(&f, &AvpgOptions { text_boxes: false, ..AvpgOptions::default() });
    let pic = Reader::default().read_picture(&img, None);
    assert!(pic.labels.is_empty() && pic.blobs.is_empty(), "{:?}", pic.labels);
    let mut r = ReaderReasoner::default();
    let s = r.score_markers(&query(&f, &img, &layout, Category::Toilet)).unwrap().answer;
    // Both key areas are open frontiers with no evidence: the same score.
    assert_eq!(s.scores.len(), 2);
    assert!((s.scores[0].1 - s.scores[1].1).abs() < 1e-9, "{s:?}");
    assert_eq!(r.legibility().labels_present, 0);
}

#[test]
fn told_the_map_in_words_the_reader_reasons_from_the_text() {
    let f = house();
    let (img, layout) = draw(&f, &AvpgOptions::default());
    let mut r = ReaderReasoner::new(Prompts::default(), topvnav_mllm::Reasoning::Text, Default::default());
    let (t, s) = r.target_and_scores(&query(&f, &img, &layout, Category::Toilet)).unwrap();
    assert!(t.prompt.as_deref().is_some_and(|p| p.contains("detected objects: toilet at")), "{:?}", t.prompt);
    assert!(t.raw.as_deref().is_some_and(|raw| raw.contains("\"units\":\"text\"")), "{:?}", t.raw);
    let scores: std::collections::HashMap<u32, f64> = s.answer.scores.iter().copied().collect();
    assert!(scores[&1] > scores[&2], "{scores:?}");
    // Beyond the east frontier (x ≈ 3.95 m), 1 m out.
    assert!(t.answer.target.x > 4.5, "{:?}", t.answer.target);
    // No picture was read, so no legibility is reported.
    assert_eq!(r.stats().legibility, None);
}

#[test]
fn the_reader_judges_with_the_configured_prior_settings() {
    use topvnav_mllm::prior::PriorConfig;
    // The bathroom east, and a path that passed the east frontier (marker 1) within 1 m.
    let mut f = house();
    f.history = vec![WorldPoint::new(0.0, 0.0), WorldPoint::new(3.2, 0.0), WorldPoint::new(0.0, 0.0)];
    let (img, layout) = draw(&f, &AvpgOptions::default());
    let scores = |prior: PriorConfig| -> (f64, f64) {
        let reply = Reader::with_prior(prior).reply(&prompt(&f, &img, &layout, Question::ScoreMarkers), Some(&img));
        let answer: serde_json::Value = serde_json::from_str(reply.lines().last().unwrap()).unwrap();
        (answer["scores"]["1"].as_f64().unwrap(), answer["scores"]["2"].as_f64().unwrap())
    };
    let default = scores(PriorConfig::default());
    // The paper preset's `tried_radius = 0`: the tried frontier counts fully again.
    let untried = scores(PriorConfig { tried_radius: 0.0, ..PriorConfig::default() });
    assert!(untried.0 > default.0 + 0.05, "tried {default:?} vs untried {untried:?}");
    // `--preset uniform-prior`: no object–room table, so the toilet no longer favours the east.
    let uniform = scores(PriorConfig { uniform: true, tried_radius: 0.0, ..PriorConfig::default() });
    assert!(untried.0 > untried.1 + 0.05, "{untried:?}");
    assert!((uniform.0 - uniform.1).abs() < (untried.0 - untried.1).abs() - 0.05, "{uniform:?} vs {untried:?}");
}

/// The house with a wall drawn across the room at x = 2.75 m (full length, no door) between
/// the east marker (3.5, 0) and a sink 1.5 m west of it; with `door`, a 1.2 m gap in the wall
/// on the line between them.
fn walled(door: bool) -> Fixture {
    let mut f = fixture(&[(Category::Sink, 2.0, 0.0), (Category::Bed, -2.5, 1.5)]);
    f.map.mark_where(|p| {
        let wall = (p.x - 2.75).abs() < 0.1 && p.y.abs() < 3.0 && !(door && p.y.abs() < 0.6);
        if wall {
            cell_flags::EXPLORED | cell_flags::OBSTACLE
        } else if p.x.abs() < 4.0 && p.y.abs() < 3.0 {
            cell_flags::EXPLORED | cell_flags::FREE
        } else {
            0
        }
    });
    f
}

#[test]
fn the_reader_reads_walls_and_does_not_count_what_lies_behind_one() {
    let score = |f: &Fixture, opts: &AvpgOptions| {
        let (img, layout) = draw(f, opts);
        let mut r = ReaderReasoner::default();
        let s = r.score_markers(&query(f, &img, &layout, Category::Toilet)).unwrap().answer;
        s.scores.iter().find(|(id, _)| *id == 1).unwrap().1
    };
    let drawn = AvpgOptions::default();
    let hidden = AvpgOptions { obstacles: false, ..AvpgOptions::default() };
    // The wall is read: its cells block, the room on either side is open.
    let (img, layout) = draw(&walled(false), &drawn);
    let pic = Reader::default().read_picture(&img, None);
    let px = |x: f64, y: f64| layout.world_to_pixel(WorldPoint::new(x, y));
    assert!(pic.walls.blocks(px(2.75, 1.0)) && pic.walls.blocks(px(2.75, -2.0)));
    assert!(!pic.walls.blocks(px(3.5, 0.0)) && !pic.walls.blocks(px(2.0, 1.0)));
    // The sink suggests a bathroom at the east marker only where no wall stands between:
    // behind the wall it counts nothing, as with no sink at all.
    let no_sink = fixture(&[(Category::Bed, -2.5, 1.5)]);
    let (behind, open, door, none) = (
        score(&walled(false), &drawn),
        score(&walled(false), &hidden),
        score(&walled(true), &drawn),
        score(&no_sink, &drawn),
    );
    assert!((behind - none).abs() < 1e-9, "behind the wall {behind}, no sink {none}");
    assert!(open > behind + 0.1, "wall not drawn {open}, drawn {behind}");
    // Through a door on the line between them the path is as short as the straight line.
    assert!((door - open).abs() < 0.02, "through the door {door}, no wall drawn {open}");
}

#[test]
fn the_reader_never_places_a_target_on_a_drawn_obstacle() {
    // An obstacle block where the target would go: 1 m beyond the east frontier.
    let mut f = house();
    f.map.mark_where(|p| {
        if (4.3..5.7).contains(&p.x) && p.y.abs() < 1.0 {
            cell_flags::EXPLORED | cell_flags::OBSTACLE
        } else if p.x.abs() < 4.0 && p.y.abs() < 3.0 {
            cell_flags::EXPLORED | cell_flags::FREE
        } else {
            0
        }
    });
    let opts = AvpgOptions { view: ViewExtent::Full, ..AvpgOptions::default() };
    let (img, layout) = draw(&f, &opts);
    let pic = Reader::default().read_picture(&img, None);
    let mut r = ReaderReasoner::default();
    let t = r.predict_target(&query(&f, &img, &layout, Category::Toilet)).unwrap().answer.target;
    assert!(!pic.walls.blocks(layout.world_to_pixel(t)), "target {t:?} on an obstacle");
    // Without the block the target is 1 m out, inside where the block now is.
    let (img2, layout2) = draw(&house(), &opts);
    let free = ReaderReasoner::default().predict_target(&query(&house(), &img2, &layout2, Category::Toilet)).unwrap();
    let u = free.answer.target;
    assert!((4.3..5.7).contains(&u.x) && u.y.abs() < 1.0, "{u:?}");
    // Moved out to the block's nearest edge: no farther than from its point to that edge
    // (0.7 m at most, in a 1.4 × 2 m block) plus a 4 px cell, and just outside the block.
    let edge = (u.x - 4.3).min(5.7 - u.x).min(1.0 - u.y.abs());
    assert!(t.distance(u) <= edge + 0.25, "moved {:.2} m, the nearest edge is {edge:.2} m away", t.distance(u));
    let outside = (t.x - 4.3).min(5.7 - t.x).min(1.0 - t.y.abs());
    assert!(outside < 0.0 && outside > -0.25, "{t:?}");
}

#[test]
fn paths_around_drawn_walls_have_the_lengths_computed_by_hand() {
    use topvnav_core::prompting::avpg::palette;
    // 100 × 100 px of free floor, a wall 4 px thick at x = 48–51 (the 4 × 4 px cell column
    // 12) from top to bottom, with a door at y = 40–59 (cell rows 10–14) when asked.
    let picture = |door: bool| {
        let mut img = RgbImage { width: 100, height: 100, data: palette::FREE.repeat(100 * 100) };
        for y in 0..100usize {
            for x in 48..52usize {
                if !(door && (40..60).contains(&y)) {
                    img.data[(y * 100 + x) * 3..][..3].copy_from_slice(&palette::OBSTACLE);
                }
            }
        }
        Reader::default().read_picture(&img, None)
    };
    let (with_door, closed) = (picture(true), picture(false));
    // Cell (5, 12) to cell (20, 12): 15 straight steps of 4 px, through the door.
    let reach = with_door.walls.reach((22.0, 50.0), 1000.0);
    assert!((reach.to((82.0, 50.0)).unwrap() - 60.0).abs() < 1e-3);
    // Cell (5, 12) to cell (20, 2): 2 diagonal steps up to row 10 (the door's top row), 5
    // straight through it, 8 diagonal: 10·4√2 + 5·4 = 76.569 px, the octile distance.
    let d = reach.to((82.0, 10.0)).unwrap();
    assert!((d - (40.0 * 2f64.sqrt() + 20.0)).abs() < 1e-3, "{d}");
    // A path limit shorter than that leaves it out of reach.
    assert_eq!(with_door.walls.reach((22.0, 50.0), 70.0).to((82.0, 10.0)), None);
    // With the door shut nothing beyond the wall is reachable; the wall's own cells are.
    let shut = closed.walls.reach((22.0, 50.0), 1000.0);
    assert_eq!(shut.to((82.0, 50.0)), None);
    assert!((shut.to((50.0, 50.0)).unwrap() - 28.0).abs() < 1e-3);
    // A point on the wall moves to the nearest open cell's centre: (46, 10), 3 px west.
    assert_eq!(closed.walls.nearest_open((49.0, 10.0)), (46.0, 10.0));
    assert_eq!(closed.walls.nearest_open((30.0, 10.0)), (30.0, 10.0));
    assert!(picture(true).walls.blocks((49.0, 10.0)) && !with_door.walls.blocks((49.0, 50.0)));
}
