//! Object categories seen by the agent (detector labels, map channels) and the finer object
//! classes that only the simulator knows.

use serde::{Deserialize, Serialize};

/// Number of object categories `n` in the semantic map (paper §III-B-1: C = n + 5 channels).
pub const NUM_CATEGORIES: usize = 12;
/// The six ObjectNav goal categories; their ids equal habitat's `objectgoal` task ids.
pub const NUM_GOAL_CATEGORIES: usize = 6;

/// A label the agent's perception can output and the semantic map stores.
///
/// Ids 0..6 are the ObjectNav goals in habitat's task-id order
/// (`chair, bed, plant, toilet, tv_monitor, sofa`); the rest are context objects that the
/// language scorer uses (L3MVN's `hm3d_category` list, reduced to what the embedded world holds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Category {
    Chair = 0,
    Bed = 1,
    Plant = 2,
    Toilet = 3,
    TvMonitor = 4,
    Sofa = 5,
    Table = 6,
    Cabinet = 7,
    Sink = 8,
    Bathtub = 9,
    ChestOfDrawers = 10,
    Shelf = 11,
}

impl Category {
    pub const ALL: [Category; NUM_CATEGORIES] = [
        Category::Chair,
        Category::Bed,
        Category::Plant,
        Category::Toilet,
        Category::TvMonitor,
        Category::Sofa,
        Category::Table,
        Category::Cabinet,
        Category::Sink,
        Category::Bathtub,
        Category::ChestOfDrawers,
        Category::Shelf,
    ];
    pub const GOALS: [Category; NUM_GOAL_CATEGORIES] = [
        Category::Chair,
        Category::Bed,
        Category::Plant,
        Category::Toilet,
        Category::TvMonitor,
        Category::Sofa,
    ];

    pub fn id(self) -> u8 {
        self as u8
    }

    pub fn from_id(id: u8) -> Option<Category> {
        Self::ALL.get(id as usize).copied()
    }

    pub fn is_goal(self) -> bool {
        (self as usize) < NUM_GOAL_CATEGORIES
    }

    /// The name used in prompts and reports (habitat / L3MVN spelling, underscores kept).
    pub fn name(self) -> &'static str {
        match self {
            Category::Chair => "chair",
            Category::Bed => "bed",
            Category::Plant => "plant",
            Category::Toilet => "toilet",
            Category::TvMonitor => "tv_monitor",
            Category::Sofa => "sofa",
            Category::Table => "table",
            Category::Cabinet => "cabinet",
            Category::Sink => "sink",
            Category::Bathtub => "bathtub",
            Category::ChestOfDrawers => "chest_of_drawers",
            Category::Shelf => "shelf",
        }
    }

    pub fn from_name(name: &str) -> Option<Category> {
        let n = name.trim().to_ascii_lowercase().replace([' ', '-'], "_");
        let alias = match n.as_str() {
            "tv" | "tv_monitor" | "television" | "monitor" => "tv_monitor",
            "couch" | "sofa" => "sofa",
            "potted_plant" | "plant" => "plant",
            other => other,
        };
        Self::ALL.iter().copied().find(|c| c.name() == alias)
    }
}

/// What an object really is: known to the simulator and to named sensor models only.
///
/// Several classes map to one [`Category`] or to none; the look-alike classes (armchair, vase,
/// picture, ...) exist so that the simulated detector can confuse them the way real detectors do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum ObjectClass {
    /// No object (background / nothing rendered).
    None = 0,
    Wall = 1,
    Floor = 2,
    Ceiling = 3,
    DoorFrame = 4,
    Chair = 5,
    Armchair = 6,
    Sofa = 7,
    Bed = 8,
    PottedPlant = 9,
    Shrub = 10,
    Vase = 11,
    Toilet = 12,
    Sink = 13,
    Bathtub = 14,
    Tv = 15,
    /// A dark wall-hung frame (picture, mirror): monitor-like.
    Picture = 16,
    Table = 17,
    LowTable = 18,
    Cabinet = 19,
    ChestOfDrawers = 20,
    Shelf = 21,
    Rug = 22,
    Step = 23,
}

impl ObjectClass {
    pub const COUNT: usize = 24;

    pub fn from_id(id: u8) -> ObjectClass {
        use ObjectClass::*;
        const ALL: [ObjectClass; ObjectClass::COUNT] = [
            None,
            Wall,
            Floor,
            Ceiling,
            DoorFrame,
            Chair,
            Armchair,
            Sofa,
            Bed,
            PottedPlant,
            Shrub,
            Vase,
            Toilet,
            Sink,
            Bathtub,
            Tv,
            Picture,
            Table,
            LowTable,
            Cabinet,
            ChestOfDrawers,
            Shelf,
            Rug,
            Step,
        ];
        ALL.get(id as usize).copied().unwrap_or(None)
    }

    /// The ground-truth category of this class (what a perfect detector would say).
    pub fn category(self) -> Option<Category> {
        use ObjectClass as O;
        match self {
            O::Chair | O::Armchair => Some(Category::Chair),
            O::Sofa => Some(Category::Sofa),
            O::Bed => Some(Category::Bed),
            O::PottedPlant => Some(Category::Plant),
            O::Toilet => Some(Category::Toilet),
            O::Tv => Some(Category::TvMonitor),
            O::Sink => Some(Category::Sink),
            O::Bathtub => Some(Category::Bathtub),
            O::Table | O::LowTable => Some(Category::Table),
            O::Cabinet => Some(Category::Cabinet),
            O::ChestOfDrawers => Some(Category::ChestOfDrawers),
            O::Shelf => Some(Category::Shelf),
            O::None | O::Wall | O::Floor | O::Ceiling | O::DoorFrame => None,
            O::Shrub | O::Vase | O::Picture | O::Rug | O::Step => None,
        }
    }

    pub fn name(self) -> &'static str {
        use ObjectClass as O;
        match self {
            O::None => "none",
            O::Wall => "wall",
            O::Floor => "floor",
            O::Ceiling => "ceiling",
            O::DoorFrame => "door_frame",
            O::Chair => "chair",
            O::Armchair => "armchair",
            O::Sofa => "sofa",
            O::Bed => "bed",
            O::PottedPlant => "potted_plant",
            O::Shrub => "shrub",
            O::Vase => "vase",
            O::Toilet => "toilet",
            O::Sink => "sink",
            O::Bathtub => "bathtub",
            O::Tv => "tv",
            O::Picture => "picture",
            O::Table => "table",
            O::LowTable => "low_table",
            O::Cabinet => "cabinet",
            O::ChestOfDrawers => "chest_of_drawers",
            O::Shelf => "shelf",
            O::Rug => "rug",
            O::Step => "step",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip() {
        for c in Category::ALL {
            assert_eq!(Category::from_id(c.id()), Some(c));
            assert_eq!(Category::from_name(c.name()), Some(c));
        }
        for i in 0..ObjectClass::COUNT as u8 {
            assert_eq!(ObjectClass::from_id(i) as u8, i);
        }
        assert_eq!(Category::from_name("TV"), Some(Category::TvMonitor));
        assert_eq!(Category::from_name("couch"), Some(Category::Sofa));
        assert_eq!(Category::from_id(200), None);
    }
}
