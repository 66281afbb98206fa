//! Top-view mapping and AVPG on depth computed by hand: a wall read off a depth image, the
//! pixel ↔ world transform at several zooms, text boxes, DMS pulling boxes apart, and marker
//! discs that never cover a label.

use topvnav_core::perception::map::{Cell, MapConfig, TopViewMap};
use topvnav_core::perception::objects::ObjectInstance;
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, iou, palette, AvpgOptions, View};
use topvnav_core::{CameraPose, Category, DepthImage, Intrinsics, Observation, Pose, RgbImage, WorldPoint};

/// A level camera 0.88 m high at the origin facing east, seeing a flat wall at x = 2 m
/// (floor below it), as planar depth computed by hand.
fn wall_two_metres_ahead() -> Observation<'static> {
    let k = Intrinsics::habitat_objectnav();
    let mut data = vec![0f32; k.pixels()];
    for v in 0..k.height {
        for u in 0..k.width {
            let (_, b) = k.ray(u, v);
            // The ray drops b metres per metre of depth: it meets the floor at 0.88 / b,
            // unless the wall at depth 2 comes first.
            let d = if b > 0.0 && 0.88 / b < 2.0 { 0.88 / b } else { 2.0 };
            data[(v * k.width + u) as usize] = d.clamp(0.5, 5.0) as f32;
        }
    }
    Observation {
        rgb: RgbImage::new(k.width, k.height),
        depth: DepthImage { width: k.width, height: k.height, data: data.into(), min: 0.5, max: 5.0 },
        semantic: None,
        camera: CameraPose { pose: Pose::new(WorldPoint::new(0.0, 0.0), 0.0), height: 0.88, pitch: 0.0 },
        intrinsics: k,
    }
}

#[test]
fn a_wall_two_metres_ahead_becomes_a_line_of_obstacles_with_floor_before_it() {
    let obs = wall_two_metres_ahead();
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.integrate(&obs);
    let g = map.geometry;
    // Every obstacle cell lies within one cell of x = 2.0.
    let obstacles: Vec<Cell> =
        (0..g.size as usize * g.size as usize).map(|i| g.cell_at(i)).filter(|c| map.is_obstacle(*c)).collect();
    assert!(obstacles.len() > 40, "{} obstacle cells", obstacles.len());
    for c in &obstacles {
        let x = g.center(*c).x;
        assert!((x - 2.0).abs() <= 0.05 + 0.025, "obstacle at x = {x}");
    }
    // The wall spans the field of view: at 2 m, HFOV 79° covers y ∈ ±1.65 m.
    let ys: Vec<f64> = obstacles.iter().map(|c| g.center(*c).y).collect();
    assert!(ys.iter().cloned().fold(f64::INFINITY, f64::min) < -1.5);
    assert!(ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max) > 1.5);
    // Floor straight ahead, between the agent and the wall, is navigable.
    for x in [0.3, 0.8, 1.2, 1.6, 1.9] {
        let c = g.cell_of(WorldPoint::new(x, 0.0)).unwrap();
        assert!(map.is_free(c), "floor at x = {x} should be free");
    }
    // Behind the wall and behind the agent: unknown.
    assert!(!map.is_explored(g.cell_of(WorldPoint::new(2.5, 0.0)).unwrap()));
    assert!(!map.is_explored(g.cell_of(WorldPoint::new(-1.0, 0.0)).unwrap()));
}

fn instance(id: u32, category: Category, x: f64, y: f64) -> ObjectInstance {
    ObjectInstance::at_point(id, category, WorldPoint::new(x, y))
}

fn explored_map() -> TopViewMap {
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.integrate(&wall_two_metres_ahead());
    map
}

#[test]
fn pixel_and_world_round_trip_at_several_zooms() {
    let map = explored_map();
    let objects = [instance(1, Category::Chair, 1.0, 0.5)];
    let scene = avpg::Scene {
        now: Snapshot { step: 0, pose: Pose::default(), map: &map, objects: &objects, frontiers: &[], history: &[] },
        markers: &[],
    };
    let half_cell = 0.5 / map.geometry.cells_per_meter;
    for (w, h) in [(10.0, 10.0), (4.0, 4.0), (1.0, 1.0), (30.0, 12.0)] {
        let opts = AvpgOptions { width: 640, height: 480, ..AvpgOptions::default() };
        let (_, layout) = avpg::render(&scene, View::centered(WorldPoint::new(1.0, 0.2), w, h), &opts);
        for p in [WorldPoint::new(0.0, 0.0), WorldPoint::new(1.3, -0.7), WorldPoint::new(-0.4, 0.9)] {
            let q = layout.pixel_to_world(layout.world_to_pixel(p));
            assert!(q.distance(p) < 1e-9);
            // A pixel names a place to within half a cell even at the coarsest zoom shown.
            let px = layout.world_to_pixel(p);
            let rounded = (px.0.floor() + 0.5, px.1.floor() + 0.5);
            let back = layout.pixel_to_world(rounded);
            assert!(back.distance(p) <= half_cell.max(0.71 / layout.scale), "{w}×{h}: {p:?} → {back:?}");
        }
        // The map coordinates are the same numbers at every zoom.
        let m = layout.map.to_map_coords(WorldPoint::new(1.3, -0.7));
        assert!((m.x - 26.3).abs() < 1e-9 && (m.y - 24.3).abs() < 1e-9);
    }
}

#[test]
fn text_boxes_are_drawn_where_the_layout_says_and_switch_off_exactly_there() {
    let map = explored_map();
    let objects = [instance(1, Category::Chair, 1.0, 0.5), instance(2, Category::TvMonitor, 1.5, -0.8)];
    let scene = avpg::Scene {
        now: Snapshot { step: 0, pose: Pose::default(), map: &map, objects: &objects, frontiers: &[], history: &[] },
        markers: &[],
    };
    let opts = AvpgOptions::default();
    let view = avpg::default_view(&scene, &opts);
    let (img, layout) = avpg::render(&scene, view, &opts);
    assert_eq!(layout.text_boxes.len(), 2);
    let mut inside = std::collections::HashSet::new();
    for tb in &layout.text_boxes {
        let [x0, y0, x1, y1] = tb.rect;
        let mut box_colour = 0;
        for y in y0 as u32..y1 as u32 {
            for x in x0 as u32..x1 as u32 {
                inside.insert((x, y));
                box_colour += usize::from(img.get(x, y) == palette::TEXT_BOX);
            }
        }
        // Most of the box is its fill (the rest is text and border).
        let area = ((x1 - x0) * (y1 - y0)) as usize;
        assert!(box_colour * 2 > area, "{box_colour} of {area}");
    }
    let (off, layout_off) = avpg::render(&scene, view, &AvpgOptions { text_boxes: false, ..opts });
    assert!(layout_off.text_boxes.is_empty());
    let mut differing = 0;
    for y in 0..img.height {
        for x in 0..img.width {
            if img.get(x, y) != off.get(x, y) {
                differing += 1;
                assert!(inside.contains(&(x, y)), "pixel ({x}, {y}) changed outside every text box");
            }
        }
    }
    assert!(differing > 500);
    // The same holds for the grid: switching it off changes pixels, and the layout says so.
    let (nogrid, l) = avpg::render(&scene, view, &AvpgOptions { grid: false, ..opts });
    assert_eq!(l.grid_spacing, 0.0);
    assert!(layout.grid_spacing > 0.0);
    assert_ne!(nogrid.data, img.data);
    // And the default view frames the explored area, not the whole 50 m map.
    assert!(view.width() < 10.0, "{view:?}");
}

#[test]
fn zooming_in_pulls_overlapping_text_boxes_apart() {
    let map = explored_map();
    // Two objects 8 cm apart: at the default view their boxes overlap heavily.
    let objects = [instance(1, Category::Chair, 1.0, 0.0), instance(2, Category::Table, 1.08, 0.0)];
    let scene = avpg::Scene {
        now: Snapshot { step: 0, pose: Pose::default(), map: &map, objects: &objects, frontiers: &[], history: &[] },
        markers: &[],
    };
    let opts = AvpgOptions::default();
    let full = avpg::default_view(&scene, &opts);
    let (_, a) = avpg::render(&scene, full, &opts);
    let iou_full = iou(&a.text_boxes[0].rect, &a.text_boxes[1].rect);
    assert!(iou_full > 0.3, "{iou_full}");
    for f in [2.0, 3.0, 5.0] {
        let zoomed = View::centered(WorldPoint::new(1.04, 0.0), full.width() / f, full.height() / f);
        let (_, b) = avpg::render(&scene, zoomed, &opts);
        let iou_zoom = iou(&b.text_boxes[0].rect, &b.text_boxes[1].rect);
        assert!(iou_zoom < iou_full, "zoom {f}: {iou_zoom} vs {iou_full}");
        // Text keeps its pixel size.
        let wa = a.text_boxes[0].rect[2] - a.text_boxes[0].rect[0];
        let wb = b.text_boxes[0].rect[2] - b.text_boxes[0].rect[0];
        assert!((wa - wb).abs() <= 1.0);
    }
}

#[test]
fn a_marker_disc_that_would_cover_a_label_moves_to_the_nearest_free_spot() {
    // A 60 x 20 px box; a disc (radius 13, ring 1, gap 2: 16 px clear) at its centre
    // (130, 110) covers it. Straight down, the first free ring is 27 px out (the 9th, 3 px
    // apart): 137 − 120 = 17 ≥ 16, where 24 px gives 14; the directions before "down" on
    // that ring (0, π/8, π/4, 3π/8) stay within 16 px of the box.
    let boxes = [[100.0, 100.0, 160.0, 120.0]];
    let p = avpg::place_disc((130.0, 110.0), &boxes, &[], (1000, 1000));
    assert!((p.0 - 130.0).abs() < 1e-9 && (p.1 - 137.0).abs() < 1e-9, "{p:?}");
    assert!(!avpg::disc_covers(p, &boxes[0]) && avpg::disc_covers((130.0, 134.0), &boxes[0]));
    // Free where it is: stays. A disc already at (130, 137): the next one avoids it too.
    assert_eq!(avpg::place_disc((300.0, 300.0), &boxes, &[], (1000, 1000)), (300.0, 300.0));
    let q = avpg::place_disc((130.0, 110.0), &boxes, &[p], (1000, 1000));
    assert!(!avpg::disc_covers(q, &boxes[0]) && ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt() >= 30.0, "{q:?}");
    // A key area outside the image keeps its place.
    assert_eq!(avpg::place_disc((-5.0, 110.0), &[[-40.0, 100.0, 30.0, 120.0]], &[], (1000, 1000)), (-5.0, 110.0));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(100))]

    /// On crowded maps (up to 24 objects and 10 key areas within 4 m), no marker disc
    /// covers a text box, every moved disc is joined to its key area by a leader line, and
    /// a marker's number is drawn on its disc.
    #[test]
    fn no_marker_disc_covers_a_text_box(
        objects in proptest::collection::vec((0usize..8, -2.0f64..2.0, -2.0f64..2.0), 0..24),
        areas in proptest::collection::vec((-2.0f64..2.0, -2.0f64..2.0), 1..10),
    ) {
        let map = explored_map();
        let cats = [Category::Chair, Category::Bed, Category::TvMonitor, Category::Table, Category::Sofa,
                    Category::Toilet, Category::Plant, Category::Sink];
        let objects: Vec<_> = objects.iter().enumerate()
            .map(|(i, (c, x, y))| instance(i as u32 + 1, cats[*c], *x, *y)).collect();
        let markers: Vec<_> = areas.iter().enumerate()
            .map(|(i, (x, y))| topvnav_core::prompting::key_area::KeyArea {
                id: i as u32 + 1, centroid: WorldPoint::new(*x, *y), members: vec![] })
            .collect();
        let scene = avpg::Scene { now: Snapshot { step: 0, pose: Pose::default(), map: &map, objects: &objects, frontiers: &[], history: &[] }, markers: &markers };
        let opts = AvpgOptions::default();
        let (img, layout) = avpg::render(&scene, View::centered(WorldPoint::new(0.0, 0.0), 6.0, 6.0), &opts);
        for m in &layout.markers {
            for b in &layout.text_boxes {
                proptest::prop_assert!(!avpg::disc_covers(m.pixel, &b.rect), "marker {} at {:?} covers {:?}", m.id, m.pixel, b.rect);
            }
            // The disc's fill where no number is: the marker colour, 8 px left of centre
            // (unless the agent, drawn last, stands there).
            let (x, y) = ((m.pixel.0 - 8.0) as u32, m.pixel.1 as u32);
            let near_agent = ((m.pixel.0 - layout.agent.0).powi(2) + (m.pixel.1 - layout.agent.1).powi(2)).sqrt() < 40.0;
            if !near_agent {
                proptest::prop_assert_eq!(img.get(x, y), palette::MARKER);
            }
            if m.pixel != m.anchor {
                let mid = ((m.anchor.0 + m.pixel.0) / 2.0, (m.anchor.1 + m.pixel.1) / 2.0);
                let d = ((m.anchor.0 - m.pixel.0).powi(2) + (m.anchor.1 - m.pixel.1).powi(2)).sqrt();
                // Halfway along a leader longer than the disc, the line shows (unless
                // another element is drawn over it there).
                if d > 2.0 * 14.0 && !layout.text_boxes.iter().any(|b| avpg::disc_covers(mid, &b.rect))
                    && !layout.markers.iter().any(|o| ((o.pixel.0 - mid.0).powi(2) + (o.pixel.1 - mid.1).powi(2)).sqrt() < 17.0)
                {
                    proptest::prop_assert_eq!(img.get(mid.0 as u32, mid.1 as u32), palette::MARKER);
                }
            }
        }
    }
}
