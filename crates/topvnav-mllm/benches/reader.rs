//! The picture reader on a 1000 × 1000 AVPG image of a furnished 12 × 10 m explored area
//! (16 labels, 6 markers, grid, frontiers, path): `cargo bench -p topvnav-mllm --bench
//! reader`. A decision (DMS region, then PTD target and scores) must take at most 20 ms.

use topvnav_core::perception::frontier::Frontier;
use topvnav_core::perception::map::{cell_flags, MapConfig, TopViewMap};
use topvnav_core::perception::objects::ObjectInstance;
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions, Layout};
use topvnav_core::prompting::key_area::{KeyArea, Member};
use topvnav_core::reasoning::reasoner::{Query, StepContext};
use topvnav_core::{Category, Pose, RgbImage, WorldPoint};
use topvnav_mllm::prompts::{Prompts, Question};
use topvnav_mllm::reader::Reader;

fn main() {
    divan::main();
}

struct Scene {
    map: TopViewMap,
    objects: Vec<ObjectInstance>,
    frontiers: Vec<Frontier>,
    markers: Vec<KeyArea>,
    history: Vec<WorldPoint>,
}

fn scene() -> Scene {
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.mark_where(|p| {
        let wall = (p.x.abs() - 2.0).abs() < 0.05 && p.y.abs() > 1.0;
        let inside = p.x.abs() < 6.0 && p.y.abs() < 5.0;
        u8::from(inside) * (cell_flags::EXPLORED | if wall { cell_flags::OBSTACLE } else { cell_flags::FREE })
    });
    let g = map.geometry;
    let cats = [
        Category::Toilet,
        Category::Sink,
        Category::Bed,
        Category::Nightstand,
        Category::Sofa,
        Category::TvMonitor,
        Category::Chair,
        Category::Table,
        Category::Counter,
        Category::Refrigerator,
        Category::Plant,
        Category::Lamp,
        Category::Bookshelf,
        Category::Cabinet,
        Category::Picture,
        Category::Chair,
    ];
    let objects = cats
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (x, y) = (-5.0 + 2.8 * (i % 4) as f64 + 0.3 * (i / 4) as f64, -4.0 + 2.4 * (i / 4) as f64);
            ObjectInstance::at_point(i as u32 + 1, *c, WorldPoint::new(x, y))
        })
        .collect();
    let edge = |x: f64, y0: f64| {
        let cells: Vec<_> = (0..30).map(|k| g.cell_of(WorldPoint::new(x, y0 + 0.05 * k as f64)).unwrap()).collect();
        Frontier { midpoint: cells[15], midpoint_world: g.center(cells[15]), cells }
    };
    let frontiers: Vec<Frontier> = [(5.95, -4.0), (5.95, 1.0), (-5.95, -2.0), (-5.95, 3.0), (0.0, 4.0), (3.0, -4.5)]
        .iter()
        .map(|&(x, y)| edge(x, y))
        .collect();
    let markers = frontiers
        .iter()
        .enumerate()
        .map(|(i, f)| KeyArea { id: i as u32 + 1, centroid: f.midpoint_world, members: vec![Member::Frontier(i)] })
        .collect();
    let history = (0..40).map(|k| WorldPoint::new(-3.0 + 0.15 * k as f64, -1.0 + 0.05 * k as f64)).collect();
    Scene { map, objects, frontiers, markers, history }
}

fn snapshot(s: &Scene) -> Snapshot<'_> {
    Snapshot {
        step: 50,
        pose: Pose::default(),
        map: &s.map,
        objects: &s.objects,
        frontiers: &s.frontiers,
        history: &s.history,
    }
}

fn draw(s: &Scene) -> (RgbImage, Layout) {
    let opts = AvpgOptions::default();
    let sc = avpg::Scene { now: snapshot(s), markers: &s.markers };
    avpg::render(&sc, avpg::default_view(&sc, &opts), &opts)
}

/// One decision's questions: the DMS region and the fused PTD question, on the same image.
#[divan::bench(sample_count = 20)]
fn decision(bencher: divan::Bencher) {
    let s = scene();
    let (img, layout) = draw(&s);
    let q = Query {
        image: &img,
        layout: &layout,
        goal: Category::Toilet,
        context: StepContext { now: snapshot(&s), markers: &s.markers },
    };
    let p = Prompts::default();
    let region = p.render(Question::SelectRegion, &q, false, topvnav_mllm::AnswerForm::Free);
    let ptd = p.render(Question::TargetAndScores, &q, false, topvnav_mllm::AnswerForm::Free);
    let reader = Reader::default();
    bencher.bench(|| {
        (reader.reply(divan::black_box(&region), Some(&img)), reader.reply(divan::black_box(&ptd), Some(&img)))
    });
}

/// Reading one picture (labels, markers, grid, frontiers, path, robot).
#[divan::bench(sample_count = 20)]
fn read_picture(bencher: divan::Bencher) {
    let s = scene();
    let (img, _) = draw(&s);
    let reader = Reader::default();
    bencher.bench(|| reader.read_picture(divan::black_box(&img), Some(&[1, 2, 3, 4, 5, 6])));
}
