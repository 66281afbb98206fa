//! The furnishing data file: valid, tied to its cited counts, followed by the generator within
//! binomial bounds, and not the built-in reasoner's commonsense.

use std::collections::BTreeMap;
use topvnav_core::Category;
use topvnav_sim::procgen::{generate_house, Furnishing};
use topvnav_sim::RoomType;

#[test]
fn the_built_in_file_loads_and_its_cited_numbers_are_its_probabilities() {
    let f = Furnishing::from_toml(topvnav_sim::procgen::furnishing::FURNISHING_TOML).unwrap();
    let mut cited = 0;
    for r in &f.room {
        for it in &r.items {
            if let Some(per_room) = it.per_room {
                // p × mean count reproduces the source's instances per room (to rounding),
                // times the presence of the anchor an item stands on or around.
                let expected = it.p * it.mean_count() * anchor_p(r, it);
                assert!(
                    (expected - per_room).abs() <= 0.005 + 0.005 * per_room,
                    "{} {}: p {} × {} = {expected:.4}, source says {per_room}",
                    r.room_type.name(),
                    it.category,
                    it.p,
                    it.mean_count()
                );
                assert_ne!(
                    r.source_of(it),
                    "estimate",
                    "{} {}: an estimate with a cited count",
                    r.room_type.name(),
                    it.category
                );
                cited += 1;
            }
        }
    }
    assert!(cited >= 20, "{cited} items carry a cited per-room count");
}

/// The probability that an item's anchor is in the room (1 for an item that needs none): an
/// anchored item can only be where its anchor is.
fn anchor_p(r: &topvnav_sim::procgen::furnishing::RoomFurnishing, it: &topvnav_sim::procgen::Item) -> f64 {
    match it.placement {
        topvnav_sim::procgen::Placement::Around(a) | topvnav_sim::procgen::Placement::On(a) => {
            r.items.iter().find(|o| o.category == a).map_or(0.0, |o| o.p)
        }
        _ => 1.0,
    }
}

#[test]
fn a_broken_file_names_the_field() {
    let good = topvnav_sim::procgen::furnishing::FURNISHING_TOML;
    let e = Furnishing::from_toml(&good.replacen("p = 0.962", "p = 1.962", 1)).unwrap_err().to_string();
    assert!(e.contains("room[3].items[0].p"), "{e}");
    let e = Furnishing::from_toml(&good.replacen("shape = \"bed\"", "shape = \"bunk\"", 1)).unwrap_err().to_string();
    assert!(e.contains("room[3].items[0].shape"), "{e}");
    let e = Furnishing::from_toml(&good.replacen("{ around = \"table\" }", "{ around = \"piano\" }", 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("placement"), "{e}");
}

/// Rooms of each type in 200 seeded houses, and how many of them hold each category.
fn census() -> BTreeMap<RoomType, (usize, BTreeMap<Category, usize>)> {
    let mut out: BTreeMap<RoomType, (usize, BTreeMap<Category, usize>)> = BTreeMap::new();
    for seed in 0..200 {
        let s = generate_house(10_000 + seed);
        for (ri, room) in s.rooms.iter().enumerate() {
            let e = out.entry(room.room_type).or_default();
            e.0 += 1;
            let mut here: Vec<Category> =
                s.objects.iter().filter(|o| s.room_at(o.boxes[0].center) == Some(ri)).map(|o| o.category).collect();
            here.sort();
            here.dedup();
            for c in here {
                *e.1.entry(c).or_default() += 1;
            }
        }
    }
    out
}

#[test]
fn two_hundred_houses_hold_what_the_file_says_within_binomial_bounds() {
    let f = Furnishing::built_in();
    let census = census();
    let mut checked = 0;
    let mut off = Vec::new();
    for r in &f.room {
        let Some((rooms, held)) = census.get(&r.room_type) else { continue };
        let n = *rooms as f64;
        for it in &r.items {
            let p = it.p * anchor_p(r, it);
            let seen = held.get(&it.category).copied().unwrap_or(0) as f64;
            let sigma = (n * p * (1.0 - p)).sqrt();
            // Within four binomial standard deviations (plus one room for the discrete count).
            if (seen - n * p).abs() > 4.0 * sigma + 1.0 {
                off.push(format!(
                    "{} {}: {seen} of {n} rooms, the file says {:.1} (p {p:.3})",
                    r.room_type.name(),
                    it.category,
                    n * p
                ));
            }
            checked += 1;
        }
    }
    assert!(off.is_empty(), "{} of {checked} items off:\n{}", off.len(), off.join("\n"));
    assert!(checked >= 80, "{checked} items checked");
}

/// The reasoner's room for one of the simulator's room types (its table has no closets; their
/// clothes and shelves are what it expects of bedrooms).
fn reasoner_room(t: RoomType) -> topvnav_mllm::prior::Room {
    use topvnav_mllm::prior::Room;
    match t {
        RoomType::LivingRoom => Room::Living,
        RoomType::Kitchen => Room::Kitchen,
        RoomType::DiningRoom => Room::Dining,
        RoomType::Bedroom => Room::Bedroom,
        RoomType::Bathroom => Room::Bathroom,
        RoomType::Hallway => Room::Hallway,
        RoomType::Office => Room::Office,
        RoomType::Laundry => Room::Laundry,
        RoomType::Gym => Room::Gym,
        RoomType::Closet => Room::Bedroom,
    }
}

#[test]
fn the_reasoner_neither_depends_on_the_simulator_nor_shares_its_table() {
    // The reasoner crate is built without the simulator.
    let manifest = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../topvnav-mllm/Cargo.toml")).unwrap();
    assert!(!manifest.contains("topvnav-sim"), "topvnav-mllm depends on topvnav-sim");
    // Every placement the file marks atypical is one the reasoner's commonsense gives at most
    // a tenth of the category's weight (most: none), while the houses have it.
    let f = Furnishing::built_in();
    let mut atypical = 0;
    for r in &f.room {
        for it in r.items.iter().filter(|it| it.atypical) {
            let w = topvnav_mllm::prior::rooms_of(it.category)
                .iter()
                .find(|(room, _)| *room == reasoner_room(r.room_type))
                .map_or(0.0, |(_, w)| *w);
            assert!(w <= 0.1, "{} in a {}: the reasoner gives it {w}", it.category, r.room_type.name());
            assert!(it.p > 0.0);
            atypical += 1;
        }
    }
    assert!(atypical >= 15, "{atypical} atypical placements");
    // And the tables disagree in kind: rooms the houses furnish with a category that the
    // reasoner never associates with it.
    let unknown_to_reasoner = f
        .room
        .iter()
        .flat_map(|r| r.items.iter().map(move |it| (r.room_type, it.category)))
        .filter(|&(t, c)| !topvnav_mllm::prior::rooms_of(c).iter().any(|(room, _)| *room == reasoner_room(t)))
        .count();
    assert!(unknown_to_reasoner >= 15, "{unknown_to_reasoner} placements the reasoner does not know");
}

/// How likely a room of this type is to hold the category in the built-in houses: the item's
/// `p` times its anchor's (0 where the file has no such item).
fn house_presence(f: &Furnishing, t: RoomType, c: Category) -> f64 {
    let r = f.of(t);
    r.items.iter().find(|it| it.category == c).map_or(0.0, |it| it.p * anchor_p(r, it))
}

/// The share of a category's weight the reasoner gives a room.
fn reasoner_weight(t: RoomType, c: Category) -> f64 {
    topvnav_mllm::prior::rooms_of(c).iter().find(|(room, _)| *room == reasoner_room(t)).map_or(0.0, |(_, w)| *w)
}

#[test]
fn the_two_tables_disagree_in_both_directions() {
    use Category as C;
    use RoomType as R;
    let f = Furnishing::built_in();
    // What MP3D's rooms hold and commonsense does not expect: the houses furnish at least half
    // of these rooms with it, the reasoner gives the room at most a tenth of the category.
    let houses_only = [
        (R::Office, C::Table),
        (R::Bathroom, C::Picture),
        (R::Kitchen, C::Picture),
        (R::Laundry, C::Counter),
        (R::Office, C::ChestOfDrawers),
        (R::Gym, C::TvMonitor),
        (R::Kitchen, C::Chair),
    ];
    for (t, c) in houses_only {
        let (p, w) = (house_presence(f, t, c), reasoner_weight(t, c));
        assert!(p >= 0.5 && w <= 0.1, "{c} in a {}: houses {p:.3}, reasoner {w}", t.name());
    }
    // What commonsense expects and the houses rarely or never have: the reasoner gives the room
    // at least a tenth of the category, the houses furnish at most one room in ten with it.
    let reasoner_only = [
        (R::Hallway, C::ChestOfDrawers),
        (R::DiningRoom, C::Stool),
        (R::Laundry, C::Clothes),
        (R::LivingRoom, C::Bookshelf),
        (R::Gym, C::Seating),
        (R::Bedroom, C::Clothes),
    ];
    for (t, c) in reasoner_only {
        let (p, w) = (house_presence(f, t, c), reasoner_weight(t, c));
        assert!(w >= 0.1 && p <= 0.1, "{c} in a {}: houses {p:.3}, reasoner {w}", t.name());
    }
    // And beyond the named ones, each direction has many.
    let all: Vec<(RoomType, Category)> =
        f.room.iter().flat_map(|r| Category::ALL.iter().map(move |&c| (r.room_type, c))).collect();
    let one_way = all.iter().filter(|&&(t, c)| house_presence(f, t, c) >= 0.3 && reasoner_weight(t, c) < 0.1).count();
    let other_way = all.iter().filter(|&&(t, c)| reasoner_weight(t, c) >= 0.1 && house_presence(f, t, c) < 0.1).count();
    assert!(one_way >= 10 && other_way >= 5, "{one_way} houses-only, {other_way} reasoner-only placements");
}
