//! What the model client's tests share: a small explored map with two objects and two
//! key areas, its AVPG image, and the questions asked about it.

#![allow(dead_code)]

use topvnav_core::perception::map::{cell_flags, MapConfig, TopViewMap};
use topvnav_core::perception::objects::ObjectInstance;
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions, Layout};
use topvnav_core::prompting::key_area::{KeyArea, Member};
use topvnav_core::reasoning::reasoner::{Query, StepContext};
use topvnav_core::{Category, Pose, RgbImage, WorldPoint};

/// The agent's history: it stands at the origin.
pub const H: &[WorldPoint] = &[WorldPoint::new(0.0, 0.0)];

/// A small explored map with a bathroom sink at (2, 1) next to marker 1 (with a frontier
/// member) and a sofa at (-2, 1) next to marker 2 (with a frontier member too).
pub struct Fixture {
    pub map: TopViewMap,
    pub objects: Vec<ObjectInstance>,
    pub markers: Vec<KeyArea>,
    pub frontiers: Vec<topvnav_core::perception::frontier::Frontier>,
    pub image: RgbImage,
    pub layout: Layout,
}

/// An object of `category` at `(x, y)`.
pub fn object(id: u32, category: Category, x: f64, y: f64) -> ObjectInstance {
    ObjectInstance::at_point(id, category, WorldPoint::new(x, y))
}

/// The fixture.
pub fn fixture() -> Fixture {
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.mark_where(|p| if p.x.abs() < 3.0 && p.y.abs() < 2.0 { cell_flags::EXPLORED | cell_flags::FREE } else { 0 });
    let g = map.geometry;
    let objects = vec![object(1, Category::Sink, 2.0, 1.0), object(2, Category::Sofa, -2.0, 1.0)];
    let cell = |x: f64, y: f64| g.cell_of(WorldPoint::new(x, y)).unwrap();
    let frontiers = vec![
        topvnav_core::perception::frontier::Frontier {
            cells: vec![cell(2.9, 1.5)],
            midpoint: cell(2.9, 1.5),
            midpoint_world: g.center(cell(2.9, 1.5)),
        },
        topvnav_core::perception::frontier::Frontier {
            cells: vec![cell(-2.9, 1.5)],
            midpoint: cell(-2.9, 1.5),
            midpoint_world: g.center(cell(-2.9, 1.5)),
        },
    ];
    // Each area: one frontier and one object (the sink, the sofa).
    let markers = vec![
        KeyArea { id: 1, centroid: WorldPoint::new(2.45, 1.25), members: vec![Member::Frontier(0), Member::Object(0)] },
        KeyArea {
            id: 2,
            centroid: WorldPoint::new(-2.45, 1.25),
            members: vec![Member::Frontier(1), Member::Object(1)],
        },
    ];
    let scene = avpg::Scene {
        now: Snapshot {
            step: 0,
            pose: Pose::default(),
            map: &map,
            objects: &objects,
            frontiers: &frontiers,
            history: &[WorldPoint::new(0.0, 0.0)],
        },
        markers: &markers,
    };
    let opts = AvpgOptions::default();
    let (image, layout) = avpg::render(&scene, avpg::default_view(&scene, &opts), &opts);
    Fixture { map, objects, markers, frontiers, image, layout }
}

/// A question about the fixture for `goal`, the agent having walked `history`.
pub fn query<'a>(f: &'a Fixture, goal: Category, history: &'a [WorldPoint]) -> Query<'a> {
    Query {
        image: &f.image,
        layout: &f.layout,
        goal,
        context: StepContext {
            now: Snapshot {
                step: 10,
                pose: Pose::default(),
                map: &f.map,
                objects: &f.objects,
                frontiers: &f.frontiers,
                history,
            },
            markers: &f.markers,
        },
    }
}
