//! The object vocabulary: the goal categories of HM3D and MP3D ObjectNav, plus the
//! everyday distractors that make a house look like a house.
//!
//! Names are the snake_case strings Habitat's datasets use (`tv_monitor`,
//! `chest_of_drawers`), so files and model prompts read the same everywhere.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

macro_rules! categories {
    ($( $variant:ident => $name:literal ),+ $(,)?) => {
        /// An object category the simulator can place and the agent can look for.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum Category {
            $(
                #[doc = concat!("`", $name, "`")]
                $variant,
            )+
        }

        impl Category {
            /// Every category, in declaration order.
            pub const ALL: &'static [Category] = &[$(Category::$variant),+];

            /// The snake_case name, as in Habitat's datasets.
            pub fn name(self) -> &'static str {
                match self {
                    $(Category::$variant => $name,)+
                }
            }
        }

        impl FromStr for Category {
            type Err = UnknownCategory;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($name => Ok(Category::$variant),)+
                    _ => Err(UnknownCategory(s.to_string())),
                }
            }
        }
    };
}

categories! {
    Chair => "chair",
    Table => "table",
    Picture => "picture",
    Cabinet => "cabinet",
    Cushion => "cushion",
    Sofa => "sofa",
    Bed => "bed",
    ChestOfDrawers => "chest_of_drawers",
    Plant => "plant",
    Sink => "sink",
    Toilet => "toilet",
    Stool => "stool",
    Towel => "towel",
    TvMonitor => "tv_monitor",
    Shower => "shower",
    Bathtub => "bathtub",
    Counter => "counter",
    Fireplace => "fireplace",
    GymEquipment => "gym_equipment",
    Seating => "seating",
    Clothes => "clothes",
    Nightstand => "nightstand",
    Lamp => "lamp",
    Bookshelf => "bookshelf",
    Desk => "desk",
    Wardrobe => "wardrobe",
    Refrigerator => "refrigerator",
    Stove => "stove",
    WashingMachine => "washing_machine",
    Dishwasher => "dishwasher",
    CoffeeTable => "coffee_table",
}

/// The six goal categories of HM3D ObjectNav.
pub const HM3D_GOALS: [Category; 6] =
    [Category::Chair, Category::Bed, Category::Plant, Category::Toilet, Category::TvMonitor, Category::Sofa];

/// The twenty-one goal categories of MP3D ObjectNav, in the dataset's index order.
pub const MP3D_GOALS: [Category; 21] = [
    Category::Chair,
    Category::Table,
    Category::Picture,
    Category::Cabinet,
    Category::Cushion,
    Category::Sofa,
    Category::Bed,
    Category::ChestOfDrawers,
    Category::Plant,
    Category::Sink,
    Category::Toilet,
    Category::Stool,
    Category::Towel,
    Category::TvMonitor,
    Category::Shower,
    Category::Bathtub,
    Category::Counter,
    Category::Fireplace,
    Category::GymEquipment,
    Category::Seating,
    Category::Clothes,
];

/// A name that is not in the vocabulary.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown object category `{0}` (known: chair, bed, plant, toilet, tv_monitor, sofa, … see Category::ALL)")]
pub struct UnknownCategory(pub String);

/// The names the ObjectNav community's datasets and maps give categories that are ours under
/// another name (SemExp's and Gibson's `couch`, `potted plant`, `tv`, `dining table`, `oven`).
pub const ALIASES: [(&str, Category); 6] = [
    ("couch", Category::Sofa),
    ("potted_plant", Category::Plant),
    ("tv", Category::TvMonitor),
    ("dining_table", Category::Table),
    ("oven", Category::Stove),
    ("chest_of_drawer", Category::ChestOfDrawers),
];

impl Category {
    /// A dataset's name for a category: ours (`tv_monitor`), with spaces or capitals
    /// (`Chest of drawers`), or an [`ALIASES`] name (`potted plant`); None when it names none
    /// of ours (`book`, `vase`).
    pub fn from_dataset_name(name: &str) -> Option<Category> {
        let n = name.trim().to_lowercase().replace([' ', '-'], "_");
        n.parse().ok().or_else(|| ALIASES.iter().find(|(a, _)| *a == n).map(|(_, c)| *c))
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_strings_and_json() {
        for &c in Category::ALL {
            assert_eq!(c.name().parse::<Category>(), Ok(c));
            assert_eq!(serde_json::to_string(&c).unwrap(), format!("\"{}\"", c.name()));
        }
        assert!("sofa_bed".parse::<Category>().is_err());
        assert_eq!(Category::ALL.len(), 31);
        assert!(HM3D_GOALS.iter().all(|g| MP3D_GOALS.contains(g)));
    }

    #[test]
    fn dataset_names_map_to_ours_and_unknown_ones_to_none() {
        assert_eq!(Category::from_dataset_name("couch"), Some(Category::Sofa));
        assert_eq!(Category::from_dataset_name("potted plant"), Some(Category::Plant));
        assert_eq!(Category::from_dataset_name("tv"), Some(Category::TvMonitor));
        assert_eq!(Category::from_dataset_name("dining table"), Some(Category::Table));
        assert_eq!(Category::from_dataset_name("oven"), Some(Category::Stove));
        assert_eq!(Category::from_dataset_name("Chest of drawers"), Some(Category::ChestOfDrawers));
        assert_eq!(Category::from_dataset_name("tv_monitor"), Some(Category::TvMonitor));
        assert_eq!(Category::from_dataset_name("book"), None);
        assert_eq!(Category::from_dataset_name("vase"), None);
    }
}
