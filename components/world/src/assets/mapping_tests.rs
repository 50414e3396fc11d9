//! Mapping tests: the word rule, the built-in `config/scene_mapping.toml`, mapping files.

use super::*;
use th_types::ObjectClass;

fn builtin() -> CategoryMapping {
    CategoryMapping::builtin().expect("config/scene_mapping.toml parses")
}

#[test]
fn plain_patterns_match_whole_words_and_globs_whole_names() {
    use mapping::{pattern_matches as pm, words};
    for n in [
        "Chair_01",
        "OfficeChair",
        "chair.003",
        "Chair12",
        "desk chair",
        "CHAIR",
    ] {
        assert!(pm("chair", n), "{n}");
    }
    for n in ["armchair", "Wheelchair", "a3chairf", "chairs"] {
        assert!(!pm("chair", n), "{n}");
    }
    assert!(!pm("bed", "a3bEd9f0"));
    assert_eq!(words("a3bEd9f0"), ["a", "3", "b", "ed", "9", "f", "0"]);
    assert_eq!(words("TVStand_02"), ["tv", "stand", "02"]);
    for n in ["Coffee_Table_02", "CoffeeTable", "coffee table"] {
        assert!(
            pm("coffee table", n) && pm("coffee_table", n) && pm("CoffeeTable", n),
            "{n}"
        );
    }
    assert!(!pm("coffee table", "coffee_side_table") && !pm("coffee table", "table coffee"));
    assert!(pm("chair*", "ChairXL") && !pm("chair*", "Armchair") && pm("*chair", "Armchair"));
    assert!(pm("a?c*", "abcdef") && !pm("a?c", "abcd"));
    let e = CategoryMapping::from_toml_str("[[ignore]]\npattern = \"__\"").expect_err("no words");
    assert!(matches!(e, AssetError::Mapping { .. }), "{e}");
}

#[test]
fn builtin_mapping_classifies_common_and_exported_names() {
    let m = builtin();
    use mapping::Decision::*;
    let class = |n: &str| match m.decide(n, true) {
        Rule(r) => Some(r.class),
        Ignore(_) | None => Option::None,
    };
    use ObjectClass as O;
    for (n, want) in [
        ("Chair_01", O::Chair),
        ("OfficeChair", O::Chair),
        ("Armchair", O::Armchair),
        ("Arm_Chair", O::Armchair),
        ("Coffee_Table_02", O::LowTable),
        ("CoffeeTable", O::LowTable),
        ("Dining_Table", O::Table),
        ("Bedside_Table", O::Table),
        ("door_frame", O::DoorFrame),
        ("DoorFrame", O::DoorFrame),
        ("Door_Jamb", O::DoorFrame),
        ("Cabinet_Door", O::Cabinet),
        ("Wall_Cabinet", O::Cabinet),
        ("TV_Stand", O::Cabinet),
        ("TVMonitor", O::Tv),
        ("Window_Glass", O::Wall),
        ("Windowpane", O::Wall),
        ("Bath_Mat", O::Rug),
        ("Bathtub", O::Bathtub),
        ("Flower_Pot", O::PottedPlant),
        ("Sofa_Bed", O::Sofa),
        ("Floor_Lamp", O::None),
        ("Staircase", O::Step),
        ("Ceiling.001", O::Ceiling),
    ] {
        assert_eq!(class(n), Some(want), "{n}");
    }
    for n in ["Door", "Door_01", "FrontDoor", "door.003", "Door_Handle", "Doors"] {
        assert!(matches!(m.decide(n, true), Ignore(_)), "{n} should be ignored");
        assert!(
            !matches!(m.decide(n, false), Ignore(_)),
            "{n}: ignore is skipped inside objects"
        );
    }
    for n in [
        "a3bEd9f0",
        "Toilet_Paper",
        "Wheelchair",
        "structure",
        "Cube.004",
        "Doorway",
    ] {
        assert_eq!(class(n), Option::None, "{n}");
    }
    // Every class survives the export's node names.
    for id in 1..ObjectClass::COUNT as u8 {
        let c = ObjectClass::from_id(id);
        assert_eq!(class(&format!("{}_{id}", c.name())), Some(c), "{}", c.name());
        assert_eq!(class(c.name()), Some(c), "{}", c.name());
    }
}

#[test]
fn mapping_file_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("th-world-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[rule]]\npattern = \"x\"\nclass = \"spaceship\"").expect("write");
    let e = CategoryMapping::from_file(&bad).expect_err("bad class");
    assert!(
        matches!(e, AssetError::Mapping { .. }) && e.to_string().contains("bad.toml"),
        "{e}"
    );
    let e = CategoryMapping::from_file(&dir.join("missing.toml")).expect_err("missing");
    assert!(
        matches!(e, AssetError::Io { .. }) && e.to_string().contains("missing.toml"),
        "{e}"
    );
    let good = dir.join("good.toml");
    std::fs::write(
        &good,
        "[[ignore]]\npattern = \"x\"\n[[rule]]\npattern = \"y\"\nclass = \"bed\"",
    )
    .expect("write");
    let m = CategoryMapping::from_file(&good).expect("good");
    assert_eq!((m.ignore.len(), m.classify("Y_1")), (1, Some(ObjectClass::Bed)));
    let _ = std::fs::remove_dir_all(&dir);
}
