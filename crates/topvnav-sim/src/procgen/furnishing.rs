//! The furnishing statistics of the built-in houses, read from `data/furnishing.toml`.
//!
//! What a room of each type holds, how likely, how many, how big and where is data, not code:
//! the file cites where its numbers come from (Matterport3D's region annotations for every room
//! type, 3D-FRONT's furnished bedrooms and living rooms, hand estimates where neither counts a
//! category) and marks the placements commonsense does not expect (`atypical`: a desk in a
//! bedroom, a dining table in a living room). The built-in reasoner keeps its own table and
//! never reads this one.

use crate::scene::RoomType;
use serde::Deserialize;
use std::sync::OnceLock;
use topvnav_core::Category;

/// The file's text, compiled in so that every build furnishes the same houses.
pub const FURNISHING_TOML: &str = include_str!("../../data/furnishing.toml");

/// How an object is built from boxes, in its own frame (x along its front, y to its front).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// A single box.
    Block,
    /// Frame plus headboard.
    Bed,
    /// Seat plus backrest.
    Sofa,
    /// Seat plus backrest, chair-sized.
    Chair,
    /// Top plus four legs.
    Table,
    /// Bowl plus tank.
    Toilet,
}

/// Where in a room an object goes.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Back against a wall, standing on the floor.
    Wall,
    /// On a wall at this height above the floor (pictures, towels, a wall-mounted tv).
    WallAt(f64),
    /// Near the middle of the room.
    Center,
    /// Anywhere on the floor, any orientation.
    Free,
    /// Facing an object of this category, beside it (chairs around a table).
    Around(Category),
    /// On top of an object of this category (a cushion on a sofa, a monitor on a desk).
    On(Category),
}

/// One line of a room's furnishing: what to place, how likely, how many, how big, where.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Item {
    /// What to place.
    pub category: Category,
    /// Probability that the room has any.
    pub p: f64,
    /// How many, when it has some (uniform, inclusive).
    pub count: (usize, usize),
    /// Width (along its front), depth and height ranges, metres.
    pub size: [(f64, f64); 3],
    /// Box structure.
    pub shape: Shape,
    /// Where it goes.
    pub placement: Placement,
    /// Instances per room in the cited source, where it gives them (`p` × mean count, times the
    /// `p` of the item it stands on or around, equals it).
    #[serde(default)]
    pub per_room: Option<f64>,
    /// A placement commonsense does not expect.
    #[serde(default)]
    pub atypical: bool,
    /// The source of this item's numbers when it is not the room's.
    #[serde(default)]
    pub source: Option<String>,
}

impl Item {
    /// Mean number of instances when the room has any.
    pub fn mean_count(&self) -> f64 {
        (self.count.0 + self.count.1) as f64 / 2.0
    }
}

/// The furnishing of one room type.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomFurnishing {
    /// Which rooms.
    #[serde(rename = "type")]
    pub room_type: RoomType,
    /// Where the numbers come from (`3d-front`, `estimate`).
    pub source: String,
    /// Placed in order, so anchors (a table) come before what goes around them.
    pub items: Vec<Item>,
}

impl RoomFurnishing {
    /// The source of an item's numbers.
    pub fn source_of<'a>(&'a self, item: &'a Item) -> &'a str {
        item.source.as_deref().unwrap_or(&self.source)
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Furnishing {
    /// One entry per room type.
    pub room: Vec<RoomFurnishing>,
}

/// A furnishing file that cannot be used, naming the field.
#[derive(Debug, thiserror::Error)]
pub enum FurnishingError {
    /// Not TOML of this shape.
    #[error("furnishing file: {0}")]
    Parse(String),
    /// A value that cannot be furnished.
    #[error("furnishing file: {field}: {why}")]
    Invalid {
        /// Where, e.g. `room[3].items[2].p`.
        field: String,
        /// What is wrong.
        why: String,
    },
}

/// The sources an item may name.
pub const SOURCES: [&str; 3] = ["3d-front", "mp3d", "estimate"];

impl Furnishing {
    /// Reads and checks a furnishing file: probabilities in 0–1, counts from 1, ordered size
    /// ranges, every room type once, each category once per room, anchors placed earlier, known
    /// sources.
    pub fn from_toml(text: &str) -> Result<Furnishing, FurnishingError> {
        let de = toml::Deserializer::new(text);
        let f: Furnishing = serde_path_to_error::deserialize(de).map_err(|e| FurnishingError::Parse(e.to_string()))?;
        let bad = |field: String, why: &str| Err(FurnishingError::Invalid { field, why: why.to_string() });
        for t in RoomType::ALL {
            if f.room.iter().filter(|r| r.room_type == t).count() != 1 {
                return bad(format!("room (type {})", t.name()), "every room type must appear exactly once");
            }
        }
        for (ri, r) in f.room.iter().enumerate() {
            if !SOURCES.contains(&r.source.as_str()) {
                return bad(format!("room[{ri}].source"), "unknown source");
            }
            for (ii, it) in r.items.iter().enumerate() {
                let at = |k: &str| format!("room[{ri}].items[{ii}].{k}");
                if !(0.0..=1.0).contains(&it.p) {
                    return bad(at("p"), "must lie in 0–1");
                }
                if it.count.0 == 0 || it.count.0 > it.count.1 {
                    return bad(at("count"), "must be [min, max] with 1 ≤ min ≤ max");
                }
                if it.size.iter().any(|&(lo, hi)| !(lo > 0.0 && lo <= hi && hi < 10.0)) {
                    return bad(at("size"), "each range must be 0 < min ≤ max < 10 m");
                }
                if it.source.as_deref().is_some_and(|s| !SOURCES.contains(&s)) {
                    return bad(at("source"), "unknown source");
                }
                if r.items[..ii].iter().any(|o| o.category == it.category) {
                    return bad(at("category"), "listed twice for this room");
                }
                if let Placement::Around(a) | Placement::On(a) = it.placement {
                    if !r.items[..ii].iter().any(|o| o.category == a) {
                        return bad(at("placement"), "its anchor must be listed earlier in the room");
                    }
                }
            }
        }
        Ok(f)
    }

    /// The built-in file, read once.
    pub fn built_in() -> &'static Furnishing {
        static F: OnceLock<Furnishing> = OnceLock::new();
        F.get_or_init(|| match Furnishing::from_toml(FURNISHING_TOML) {
            Ok(f) => f,
            // The file is compiled in and checked by the tests; a failure here is a build defect.
            Err(e) => panic!("crates/topvnav-sim/data/furnishing.toml: {e}"),
        })
    }

    /// The furnishing of one room type.
    pub fn of(&self, t: RoomType) -> &RoomFurnishing {
        // `from_toml` made sure every type is present.
        self.room.iter().find(|r| r.room_type == t).unwrap_or(&self.room[0])
    }
}

/// The built-in furnishing of one room type.
pub fn prior_of(t: RoomType) -> &'static [Item] {
    &Furnishing::built_in().of(t).items
}
