//! The scene model and its JSON file format (documented in `docs/scene-format.md`).
//!
//! A house is rooms (a simple polygon each, with a type), walls (segments with a
//! thickness) with door openings, and objects made of oriented boxes. Loading
//! validates everything a renderer and a navigator rely on, and every error names the
//! file and the field, e.g. `house.json: rooms[2].polygon: edges 0 and 2 cross`.

use crate::geom2d::{line_distance, polygon_contains, segment_distance, self_intersection, signed_area2, OrientedRect};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;
use topvnav_core::{Category, WorldPoint};

/// The format tag every scene file carries, so a future version can be told apart.
pub const SCENE_FORMAT: &str = "topvnav-scene/1";

/// What a room is used for; the furniture priors of the generator and the reasoners'
/// commonsense are keyed on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomType {
    /// Sofa, tv, fireplace.
    LivingRoom,
    /// Counter, stove, refrigerator.
    Kitchen,
    /// Table and chairs.
    DiningRoom,
    /// Bed, nightstands, wardrobe.
    Bedroom,
    /// Toilet, sink, bathtub or shower.
    Bathroom,
    /// A corridor.
    Hallway,
    /// Desk, chair, bookshelf.
    Office,
    /// Washing machine.
    Laundry,
    /// Gym equipment.
    Gym,
    /// A small storage room off a bedroom or a corridor: clothes, shelves, clutter.
    Closet,
}

impl RoomType {
    /// Every room type.
    pub const ALL: [RoomType; 10] = [
        RoomType::LivingRoom,
        RoomType::Kitchen,
        RoomType::DiningRoom,
        RoomType::Bedroom,
        RoomType::Bathroom,
        RoomType::Hallway,
        RoomType::Office,
        RoomType::Laundry,
        RoomType::Gym,
        RoomType::Closet,
    ];

    /// The snake_case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            RoomType::LivingRoom => "living_room",
            RoomType::Kitchen => "kitchen",
            RoomType::DiningRoom => "dining_room",
            RoomType::Bedroom => "bedroom",
            RoomType::Bathroom => "bathroom",
            RoomType::Hallway => "hallway",
            RoomType::Office => "office",
            RoomType::Laundry => "laundry",
            RoomType::Gym => "gym",
            RoomType::Closet => "closet",
        }
    }
}

impl fmt::Display for RoomType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

fn default_format() -> String {
    SCENE_FORMAT.to_string()
}
fn default_wall_height() -> f64 {
    2.6
}
fn default_wall_thickness() -> f64 {
    0.1
}
fn default_door_height() -> f64 {
    2.1
}

/// A whole house.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Always [`SCENE_FORMAT`].
    #[serde(default = "default_format")]
    pub format: String,
    /// A human-readable name.
    pub name: String,
    /// Height of walls and ceiling above the floor, metres.
    #[serde(default = "default_wall_height")]
    pub wall_height: f64,
    /// Thickness of walls that do not say otherwise, metres.
    #[serde(default = "default_wall_thickness")]
    pub wall_thickness: f64,
    /// The rooms; their union is the floor.
    pub rooms: Vec<Room>,
    /// Wall centre lines.
    pub walls: Vec<Wall>,
    /// Openings in walls.
    #[serde(default)]
    pub doors: Vec<Door>,
    /// Windows: openings with a sill, to see through and not to pass.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<Window>,
    /// The furniture and everything else an agent may look for.
    #[serde(default)]
    pub objects: Vec<Object>,
    /// Solids without a category: in the way and in sight, never detected or looked for (an
    /// imported map's furniture that has no name, a pillar).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObjectBox>,
}

/// A room: a simple polygon (any shape, L-shaped included) and its type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    /// What the room is.
    #[serde(rename = "type")]
    pub room_type: RoomType,
    /// Corners in order (either winding), metres; usually on wall centre lines.
    pub polygon: Vec<WorldPoint>,
}

/// A straight wall from floor to ceiling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// One end of the centre line.
    pub from: WorldPoint,
    /// The other end.
    pub to: WorldPoint,
    /// Thickness, metres; the scene's `wall_thickness` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f64>,
}

/// An opening in a wall, from the floor to `height`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Door {
    /// Centre of the opening, on a wall's centre line.
    pub center: WorldPoint,
    /// Width along the wall, metres.
    pub width: f64,
    /// Height of the opening, metres.
    #[serde(default = "default_door_height")]
    pub height: f64,
}

/// A window: an opening in a wall from `sill` to `top` above the floor. The camera sees
/// through it; the wall below the sill keeps the agent in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Centre of the opening, on a wall's centre line.
    pub center: WorldPoint,
    /// Width along the wall, metres.
    pub width: f64,
    /// Height of the sill above the floor, metres.
    #[serde(default = "default_sill")]
    pub sill: f64,
    /// Height of the opening's top above the floor, metres.
    #[serde(default = "default_window_top")]
    pub top: f64,
}

fn default_sill() -> f64 {
    0.9
}
fn default_window_top() -> f64 {
    2.1
}

/// One object instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Instance id, unique in the scene, at least 1 (0 means "no object" in semantic images).
    pub id: u32,
    /// What it is.
    pub category: Category,
    /// Its shape as one or more boxes.
    pub boxes: Vec<ObjectBox>,
}

/// A box standing upright: an oriented rectangle on the floor plane, lifted and extruded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectBox {
    /// Centre of the footprint, metres.
    pub center: WorldPoint,
    /// Size along the box's own x, its own y, and up, metres.
    pub size: [f64; 3],
    /// Rotation of the box's x axis from +x, radians counter-clockwise.
    #[serde(default)]
    pub yaw: f64,
    /// Height of the box's bottom above the floor, metres.
    #[serde(default)]
    pub elevation: f64,
}

impl ObjectBox {
    /// The footprint on the floor plane.
    pub fn footprint(&self) -> OrientedRect {
        OrientedRect::new(self.center, (self.size[0], self.size[1]), self.yaw)
    }

    /// Bottom and top heights above the floor.
    pub fn z_range(&self) -> (f64, f64) {
        (self.elevation, self.elevation + self.size[2])
    }
}

impl Wall {
    /// Length of the centre line.
    pub fn length(&self) -> f64 {
        self.from.distance(self.to)
    }
}

/// `file: field: message`, the field left out when empty and the file when the message
/// names it already (an error of `topvnav_files`).
pub(crate) fn located(file: &str, field: &str, message: &str) -> String {
    match (field.is_empty(), message.starts_with(file) || message.starts_with(&format!("cannot read {file}"))) {
        (true, true) => message.to_string(),
        (true, false) => format!("{file}: {message}"),
        (false, _) => format!("{file}: {field}: {message}"),
    }
}

/// A scene that could not be read, parsed or validated: which file, which field, what.
#[derive(Debug, thiserror::Error)]
#[error("{}", crate::scene::located(file, field, message))]
pub struct SceneError {
    /// The file (or `<memory>` for a scene built in code).
    pub file: String,
    /// The offending field as a path, e.g. `objects[3].boxes[0].size`; empty for the file
    /// as a whole.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl Scene {
    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = topvnav_files::read_text(path, topvnav_files::Kind::Scene).map_err(|e| SceneError {
            file: file.clone(),
            field: "".into(),
            message: e.to_string(),
        })?;
        Self::from_json(&text, &file)
    }

    /// Parses and validates scene JSON; `file` names the source in errors. What loading had to
    /// mend (a door clipped to its wall) is printed to stderr as `warning: FILE: …`;
    /// [`Scene::from_json_noting`] hands it back instead.
    pub fn from_json(text: &str, file: &str) -> Result<Scene, SceneError> {
        let mut notes = Vec::new();
        let scene = Self::from_json_noting(text, file, &mut notes)?;
        for n in notes {
            eprintln!("warning: {file}: {n}");
        }
        Ok(scene)
    }

    /// [`Scene::from_json`], with what loading mended appended to `notes` (one line each, naming
    /// the field) rather than printed.
    pub fn from_json_noting(text: &str, file: &str, notes: &mut Vec<String>) -> Result<Scene, SceneError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = e.path().to_string();
            SceneError {
                file: file.to_string(),
                field: if path == "." { "".into() } else { path },
                message: e.into_inner().to_string(),
            }
        })?;
        de.end().map_err(|e| SceneError {
            file: file.to_string(),
            field: "".into(),
            message: format!("{e}: a scene file holds one JSON document"),
        })?;
        let mut scene = scene;
        scene.join_walls_under_doors();
        scene.clip_overhanging_doors(notes);
        scene.validate().map_err(|(field, message)| SceneError { file: file.to_string(), field, message })?;
        Ok(scene)
    }

    /// Joins the collinear wall pieces a door spans into one wall, as floor plans often draw
    /// a wall in pieces that meet inside a doorway. For a door that lies in no single wall,
    /// every piece whose centre-line *segment* passes within half its thickness of the door's
    /// centre is a candidate line; on it, the pieces of that thickness whose spans touch or
    /// overlap the door's, one after another, are one wall, joined when the door's width lies
    /// inside it. Candidates are tried in an order of their geometry, never of `walls[]`, and
    /// a joined wall runs from its lexicographically smaller end: the result does not depend
    /// on the order the walls are listed in. Walls no door needs joined are left as they are.
    fn join_walls_under_doors(&mut self) {
        const TOL: f64 = 1e-3;
        let key = |w: &Wall| {
            let (a, b) = ordered_ends(w);
            [a.x, a.y, b.x, b.y]
        };
        for d in self.doors.clone() {
            if self.wall_of_door(&d).is_some() {
                continue;
            }
            let mut seeds: Vec<usize> = (0..self.walls.len())
                .filter(|&i| {
                    let w = &self.walls[i];
                    w.length() > 0.0 && segment_distance(d.center, w.from, w.to) <= self.thickness_of(w) / 2.0 + TOL
                })
                .collect();
            seeds.sort_by(|&i, &j| {
                key(&self.walls[i]).partial_cmp(&key(&self.walls[j])).unwrap_or(std::cmp::Ordering::Equal)
            });
            let Some((lo, hi, used, a, dir)) = seeds.iter().find_map(|&seed| self.cluster_under(&d, seed, TOL)) else {
                continue; // the pieces leave part of the door bare: validation says so
            };
            let keep = used[0];
            self.walls[keep].from = a + dir * lo;
            self.walls[keep].to = a + dir * hi;
            for &i in used[1..].iter().rev() {
                self.walls.remove(i);
            }
        }
    }

    /// The pieces on the line of wall `seed` (its thickness, both ends on its centre line)
    /// whose spans chain, touching or overlapping, outwards from the door's span: the
    /// joined span `(lo, hi)` along the line from `a` in direction `dir`, and the pieces
    /// (sorted indices, at least two), when the joined span holds the whole door.
    fn cluster_under(&self, d: &Door, seed: usize, tol: f64) -> Option<(f64, f64, Vec<usize>, WorldPoint, WorldPoint)> {
        let (a, b) = ordered_ends(&self.walls[seed]);
        let dir = (b - a) * (1.0 / a.distance(b));
        let t = |p: WorldPoint| (p - a).dot(dir);
        let thickness = self.thickness_of(&self.walls[seed]);
        let mut spans: Vec<(f64, f64, usize)> = (0..self.walls.len())
            .filter(|&i| {
                let w = &self.walls[i];
                w.length() > 0.0
                    && (self.thickness_of(w) - thickness).abs() <= tol
                    && line_distance(w.from, a, b) <= tol
                    && line_distance(w.to, a, b) <= tol
            })
            .map(|i| {
                let (u, v) = (t(self.walls[i].from), t(self.walls[i].to));
                (u.min(v), u.max(v), i)
            })
            .collect();
        spans.sort_by(|x, y| (x.0, x.1).partial_cmp(&(y.0, y.1)).unwrap_or(std::cmp::Ordering::Equal));
        let c = t(d.center);
        let (need_lo, need_hi) = (c - d.width / 2.0, c + d.width / 2.0);
        // Grow the span from the door's centre over every piece that touches it, to a fixed
        // point: a set property, whatever the pieces' order.
        let (mut lo, mut hi) = (c, c);
        let mut used: Vec<usize> = Vec::new();
        loop {
            let before = used.len();
            for &(u, v, i) in &spans {
                if !used.contains(&i) && u <= hi + tol && v >= lo - tol && (u < need_hi && v > need_lo) {
                    (lo, hi) = (lo.min(u), hi.max(v));
                    used.push(i);
                }
            }
            if used.len() == before {
                break;
            }
        }
        used.sort_unstable();
        (used.len() >= 2 && lo <= need_lo + tol && hi >= need_hi - tol).then_some((lo, hi, used, a, dir))
    }

    /// Clips a door that overhangs the end of its wall by at most the wall's thickness (a floor
    /// plan's rounding, or a door drawn to the outer face of a thicker wall at a corner) to
    /// the wall, noting it; of several walls it could belong to, the one it overhangs least.
    /// A door that overhangs further is left for validation to reject.
    fn clip_overhanging_doors(&mut self, notes: &mut Vec<String>) {
        for di in 0..self.doors.len() {
            let d = self.doors[di].clone();
            if self.wall_of_door(&d).is_some() {
                continue;
            }
            let clipped = self.walls.iter().filter_map(|w| {
                let len = w.length();
                let half = self.thickness_of(w) / 2.0;
                if len <= 0.0 || segment_distance(d.center, w.from, w.to) > half + 1e-3 {
                    return None;
                }
                let dir = (w.to - w.from) * (1.0 / len);
                let c = (d.center - w.from).dot(dir);
                let (lo, hi) = (c - d.width / 2.0, c + d.width / 2.0);
                let over = (-lo).max(hi - len);
                if over <= 0.0 || over > 2.0 * half + 1e-6 || !(0.0..=len).contains(&c) {
                    return None;
                }
                let (lo, hi) = (lo.max(0.0), hi.min(len));
                // Back onto the centre line, as `wall_of_door` expects.
                Some((w.from + dir * ((lo + hi) / 2.0), hi - lo, over))
            });
            let clipped = clipped.min_by(|x, y| {
                (x.2, x.0.x, x.0.y).partial_cmp(&(y.2, y.0.x, y.0.y)).unwrap_or(std::cmp::Ordering::Equal)
            });
            if let Some((center, width, over)) = clipped {
                notes.push(format!(
                    "doors[{di}] overhangs its wall by {over:.3} m; clipped to {width:.3} m wide, centred at ({:.3}, {:.3})",
                    center.x, center.y
                ));
                self.doors[di].center = center;
                self.doors[di].width = width;
            }
        }
    }

    /// The scene as pretty JSON (deterministic: same scene, same bytes).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Thickness of wall `i`.
    pub fn thickness_of(&self, wall: &Wall) -> f64 {
        wall.thickness.unwrap_or(self.wall_thickness)
    }

    /// The index of the wall a door lies in, if any: its centre on the wall's centre line
    /// (within half the thickness) and its whole width inside the wall's length.
    pub fn wall_of_door(&self, door: &Door) -> Option<usize> {
        self.wall_of_opening(door.center, door.width)
    }

    /// The index of the wall an opening `width` wide centred on `center` lies in (a door's
    /// or a window's): on the wall's centre line, within its length.
    pub fn wall_of_opening(&self, center: WorldPoint, width: f64) -> Option<usize> {
        self.walls.iter().position(|w| {
            let len = w.length();
            if len <= 0.0 {
                return false;
            }
            let t = (center - w.from).dot(w.to - w.from) / len;
            segment_distance(center, w.from, w.to) <= self.thickness_of(w) / 2.0 + 1e-3
                && t - width / 2.0 >= -1e-6
                && t + width / 2.0 <= len + 1e-6
        })
    }

    /// The index of the room containing `p`, if any.
    pub fn room_at(&self, p: WorldPoint) -> Option<usize> {
        self.rooms.iter().position(|r| polygon_contains(&r.polygon, p))
    }

    /// Checks every invariant the simulator relies on, and the limits that keep loading and
    /// simulating bounded ([`LIMITS`]); the error is `(field, message)`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |field: String, msg: &str| Err((field, msg.to_string()));
        let too_many = |field: &str, n: usize, max: usize| {
            (n > max).then(|| (field.to_string(), format!("{n} entries; a scene may have at most {max}")))
        };
        let corners: usize = self.rooms.iter().map(|r| r.polygon.len()).sum();
        for (field, n, max) in [
            ("rooms", self.rooms.len(), LIMITS.rooms),
            ("rooms[*].polygon", corners, LIMITS.corners),
            ("walls", self.walls.len(), LIMITS.walls),
            ("doors", self.doors.len(), LIMITS.doors),
            ("windows", self.windows.len(), LIMITS.doors),
            ("objects", self.objects.len(), LIMITS.objects),
        ] {
            if let Some(e) = too_many(field, n, max) {
                return Err(e);
            }
        }
        within("wall_height", self.wall_height, LIMITS.height)?;
        within("wall_thickness", self.wall_thickness, LIMITS.thickness)?;
        if self.format != SCENE_FORMAT {
            return bad("format".into(), &format!("expected \"{SCENE_FORMAT}\", found \"{}\"", self.format));
        }
        positive("wall_height", self.wall_height)?;
        positive("wall_thickness", self.wall_thickness)?;
        if self.rooms.is_empty() {
            return bad("rooms".into(), "a scene needs at least one room");
        }
        let mut house_lo = WorldPoint::new(f64::INFINITY, f64::INFINITY);
        let mut house_hi = WorldPoint::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for (i, room) in self.rooms.iter().enumerate() {
            let field = format!("rooms[{i}].polygon");
            if room.polygon.len() < 3 {
                return bad(field, "a polygon needs at least 3 corners");
            }
            for (k, p) in room.polygon.iter().enumerate() {
                finite_point(&format!("{field}[{k}]"), *p)?;
            }
            let (lo, hi) = room.polygon.iter().fold(
                (WorldPoint::new(f64::INFINITY, f64::INFINITY), WorldPoint::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
                |(lo, hi), p| {
                    (WorldPoint::new(lo.x.min(p.x), lo.y.min(p.y)), WorldPoint::new(hi.x.max(p.x), hi.y.max(p.y)))
                },
            );
            house_lo = WorldPoint::new(house_lo.x.min(lo.x), house_lo.y.min(lo.y));
            house_hi = WorldPoint::new(house_hi.x.max(hi.x), house_hi.y.max(hi.y));
            if house_hi.x - house_lo.x > LIMITS.extent || house_hi.y - house_lo.y > LIMITS.extent {
                return Err((
                    field,
                    format!(
                        "the house would span more than {} m (rooms up to here cover {:.0} m × {:.0} m)",
                        LIMITS.extent,
                        house_hi.x - house_lo.x,
                        house_hi.y - house_lo.y
                    ),
                ));
            }
            if let Some((a, b)) = self_intersection(&room.polygon) {
                return Err((field, format!("the polygon is self-intersecting: edges {a} and {b} touch")));
            }
            if signed_area2(&room.polygon).abs() < 1e-6 {
                return bad(field, "the polygon has no area");
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            finite_point(&format!("walls[{i}].from"), w.from)?;
            finite_point(&format!("walls[{i}].to"), w.to)?;
            if let Some(t) = w.thickness {
                within(&format!("walls[{i}].thickness"), t, LIMITS.thickness)?;
            }
            for (end, p) in [("from", w.from), ("to", w.to)] {
                if !near_house(p, house_lo, house_hi) {
                    return bad(format!("walls[{i}].{end}"), "the wall lies far outside every room");
                }
            }
            if w.length() < 1e-6 {
                return bad(format!("walls[{i}]"), "the wall has zero length");
            }
        }
        for (i, d) in self.doors.iter().enumerate() {
            finite_point(&format!("doors[{i}].center"), d.center)?;
            within(&format!("doors[{i}].width"), d.width, LIMITS.door_width)?;
            within(&format!("doors[{i}].height"), d.height, LIMITS.height)?;
            if d.height > self.wall_height {
                return bad(format!("doors[{i}].height"), "the door is taller than the walls");
            }
            if self.wall_of_door(d).is_none() {
                return bad(
                    format!("doors[{i}].center"),
                    "the door lies in no wall (its centre must be on a wall's centre line and its width inside the wall)",
                );
            }
        }
        for (i, w) in self.windows.iter().enumerate() {
            finite_point(&format!("windows[{i}].center"), w.center)?;
            within(&format!("windows[{i}].width"), w.width, LIMITS.door_width)?;
            finite(&format!("windows[{i}].sill"), w.sill)?;
            if w.sill < 0.0 {
                return bad(format!("windows[{i}].sill"), "the sill is below the floor");
            }
            within(&format!("windows[{i}].top"), w.top, LIMITS.height)?;
            if w.top <= w.sill {
                return bad(format!("windows[{i}].top"), "the window's top is not above its sill");
            }
            if w.top > self.wall_height {
                return bad(format!("windows[{i}].top"), "the window is taller than the walls");
            }
            if self.wall_of_opening(w.center, w.width).is_none() {
                return bad(
                    format!("windows[{i}].center"),
                    "the window lies in no wall (its centre must be on a wall's centre line and its width inside the wall)",
                );
            }
        }
        let mut ids = std::collections::BTreeSet::new();
        if let Some(e) = too_many("obstacles", self.obstacles.len(), LIMITS.walls) {
            return Err(e);
        }
        for (k, b) in self.obstacles.iter().enumerate() {
            check_box(self, &format!("obstacles[{k}]"), b, "the obstacle lies outside every room")?;
        }
        for (i, o) in self.objects.iter().enumerate() {
            if o.id == 0 {
                return bad(format!("objects[{i}].id"), "instance id 0 is reserved for \"no object\"");
            }
            if !ids.insert(o.id) {
                return Err((format!("objects[{i}].id"), format!("instance id {} is used twice", o.id)));
            }
            if o.boxes.is_empty() {
                return bad(format!("objects[{i}].boxes"), "an object needs at least one box");
            }
            if let Some(e) = too_many(&format!("objects[{i}].boxes"), o.boxes.len(), LIMITS.boxes) {
                return Err(e);
            }
            for (k, b) in o.boxes.iter().enumerate() {
                check_box(self, &format!("objects[{i}].boxes[{k}]"), b, "the object lies outside every room")?;
            }
        }
        Ok(())
    }
}

/// The checks of one box (an object's or an obstacle's) at field `f`.
fn check_box(scene: &Scene, f: &str, b: &ObjectBox, outside: &str) -> Result<(), (String, String)> {
    finite_point(&format!("{f}.center"), b.center)?;
    for (j, s) in b.size.iter().enumerate() {
        within(&format!("{f}.size[{j}]"), *s, LIMITS.box_size)?;
    }
    finite(&format!("{f}.yaw"), b.yaw)?;
    finite(&format!("{f}.elevation"), b.elevation)?;
    if b.elevation > LIMITS.height {
        return Err((format!("{f}.elevation"), "the box floats higher than any wall".into()));
    }
    if b.elevation < 0.0 {
        return Err((format!("{f}.elevation"), "boxes cannot start below the floor".into()));
    }
    if scene.room_at(b.center).is_none() {
        return Err((format!("{f}.center"), outside.into()));
    }
    Ok(())
}

/// What a scene may hold: enough for any real home (HM3D's largest scenes have a few hundred
/// objects over less than 100 m), and few enough that loading, compiling and the navigation
/// grid (5 cm cells over the house's extent) stay bounded.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Rooms.
    pub rooms: usize,
    /// Room corners, all rooms together.
    pub corners: usize,
    /// Walls.
    pub walls: usize,
    /// Doors, and windows.
    pub doors: usize,
    /// Objects.
    pub objects: usize,
    /// Boxes of one object.
    pub boxes: usize,
    /// The house's width and depth, metres.
    pub extent: f64,
    /// Walls, doors and box elevations, metres.
    pub height: f64,
    /// Wall thickness, metres.
    pub thickness: f64,
    /// Door width, metres.
    pub door_width: f64,
    /// A box's sides, metres.
    pub box_size: f64,
}

/// The limits every scene is checked against.
pub const LIMITS: Limits = Limits {
    rooms: 1000,
    corners: 4000,
    walls: 10_000,
    doors: 5000,
    objects: 5000,
    boxes: 64,
    extent: 200.0,
    height: 20.0,
    thickness: 2.0,
    door_width: 20.0,
    box_size: 50.0,
};

/// Whether `p` lies within the house's bounds grown by 10 m.
/// A wall's ends, the lexicographically smaller (x, then y) first: a direction along the
/// wall that does not depend on how it was drawn.
fn ordered_ends(w: &Wall) -> (WorldPoint, WorldPoint) {
    if (w.from.x, w.from.y) <= (w.to.x, w.to.y) {
        (w.from, w.to)
    } else {
        (w.to, w.from)
    }
}

fn near_house(p: WorldPoint, lo: WorldPoint, hi: WorldPoint) -> bool {
    p.x >= lo.x - 10.0 && p.x <= hi.x + 10.0 && p.y >= lo.y - 10.0 && p.y <= hi.y + 10.0
}

/// A positive number no larger than `max`.
fn within(field: &str, v: f64, max: f64) -> Result<(), (String, String)> {
    positive(field, v)?;
    if v > max {
        return Err((field.to_string(), format!("{v} is larger than the most a scene may have, {max}")));
    }
    Ok(())
}

fn finite(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((field.to_string(), format!("expected a finite number, found {v}")))
    }
}

fn positive(field: &str, v: f64) -> Result<(), (String, String)> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err((field.to_string(), format!("expected a positive number, found {v}")))
    }
}

fn finite_point(field: &str, p: WorldPoint) -> Result<(), (String, String)> {
    finite(field, p.x)?;
    finite(field, p.y)
}
