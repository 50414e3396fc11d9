use super::*;

fn with(from: &str, to: &str) -> Result<Graph, GraphError> {
    assert!(
        BUILTIN_GRAPH.contains(from),
        "test edit `{from}` not in the graph file"
    );
    Graph::from_toml(&BUILTIN_GRAPH.replacen(from, to, 1), "test")
}

fn err_text(r: Result<Graph, GraphError>) -> String {
    match r {
        Ok(_) => panic!("the graph was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn builtin_graph_is_valid_and_ordered_by_data_flow() {
    let g = Graph::builtin().unwrap();
    assert_eq!(
        g.order(),
        &[
            StageId::Perception,
            StageId::Mapping,
            StageId::Policy,
            StageId::Planner,
            StageId::Environment
        ]
    );
    assert!(g.reads(StageId::Mapping, Stream::Marks));
    assert!(g
        .stage(StageId::Mapping)
        .inputs
        .iter()
        .any(|i| i.stream == Stream::Marks && i.prev));
    assert!(g.writes(StageId::Policy, Stream::Goal));
    let obs: Vec<StageId> = g.consumers(Stream::Obs).collect();
    assert_eq!(obs, vec![StageId::Perception, StageId::Mapping, StageId::Policy]);
    assert!(g.describe().starts_with("1. perception"));
}

#[test]
fn file_order_does_not_change_the_step_order() {
    // Planner declared before perception: data flow still decides.
    let text = BUILTIN_GRAPH.replacen("name = \"planner\"", "name = \"TMP\"", 1);
    let text = text.replacen("name = \"perception\"", "name = \"planner\"", 1);
    let text = text.replacen("name = \"TMP\"", "name = \"perception\"", 1);
    // Swap the bodies too, so each name keeps its own role and streams.
    let text = text
        .replacen(
            "role = \"frame\"\ninputs = [\"obs\", \"gt\"]\noutputs = [\"seg\"]",
            "@P@",
            1,
        )
        .replacen(
            "role = \"actuator\"\ninputs = [\"map\", \"goal\", \"override\"]\noutputs = [\"action\"]",
            "role = \"frame\"\ninputs = [\"obs\", \"gt\"]\noutputs = [\"seg\"]",
            1,
        )
        .replacen(
            "@P@",
            "role = \"actuator\"\ninputs = [\"map\", \"goal\", \"override\"]\noutputs = [\"action\"]",
            1,
        );
    let g = Graph::from_toml(&text, "swapped").unwrap();
    assert_eq!(g.order()[0], StageId::Perception);
    assert_eq!(g.order()[3], StageId::Planner);
}

#[test]
fn an_unmarked_feedback_edge_is_a_cycle() {
    let e = err_text(with("\"marks@prev\"", "\"marks\""));
    assert!(
        e.contains("cycle") && e.contains("mapping") && e.contains("@prev"),
        "{e}"
    );
}

#[test]
fn errors_name_the_stage_and_the_stream() {
    let e = err_text(with("inputs = [\"obs\", \"gt\"]", "inputs = [\"obs\"]"));
    assert!(e.contains("`perception`") && e.contains("`gt`"), "{e}");
    let e = err_text(with(
        "inputs = [\"obs\", \"gt\"]",
        "inputs = [\"obs\", \"gt\", \"lidar\"]",
    ));
    assert!(e.contains("`perception`") && e.contains("`lidar`"), "{e}");
    let e = err_text(with("type = \"MapView\"", "type = \"Segmentation\""));
    assert!(e.contains("`map`") && e.contains("carries MapView"), "{e}");
    let e = err_text(with("outputs = [\"seg\"]", "outputs = [\"seg\", \"map\"]"));
    assert!(e.contains("`perception`") && e.contains("`map`"), "{e}");
    let e = err_text(with("name = \"planner\"", "name = \"planer\""));
    assert!(e.contains("`planer`") && e.contains("adapter"), "{e}");
    let e = err_text(with("role = \"decision\"", "role = \"frame\""));
    assert!(e.contains("`policy`") && e.contains("Decision"), "{e}");
    let e = err_text(with(
        "inputs = [\"obs\", \"gt\", \"seg\", \"map\"]",
        "inputs = [\"obs@next\", \"gt\", \"seg\", \"map\"]",
    ));
    assert!(e.contains("`policy`") && e.contains("@next"), "{e}");
}

#[test]
fn a_missing_stage_or_stream_declaration_is_refused() {
    let e = err_text(with("[[stream]]\nname = \"stats\"\ntype = \"PolicyStats\"\n", ""));
    assert!(e.contains("`policy`") && e.contains("`stats`"), "{e}");
    let start = BUILTIN_GRAPH.find("[[stage]]\nname = \"planner\"").unwrap();
    let end = BUILTIN_GRAPH[start..].find("\n\n").unwrap() + start;
    let e = err_text(Graph::from_toml(
        &format!("{}{}", &BUILTIN_GRAPH[..start], &BUILTIN_GRAPH[end..]),
        "test",
    ));
    assert!(e.contains("`planner`") && e.contains("missing"), "{e}");
    let e = err_text(Graph::from_toml("stage = 3", "test"));
    assert!(e.contains("graph test"), "{e}");
}

#[test]
fn a_consumer_past_the_qos_slots_is_refused() {
    // The goal stream has one consumer slot (the planner); the mapping stage reading it too
    // would starve one of them.
    let e = err_text(with(
        "inputs = [\"obs\", \"seg\", \"marks@prev\"]",
        "inputs = [\"obs\", \"seg\", \"marks@prev\", \"goal@prev\"]",
    ));
    assert!(e.contains("`goal`") && e.contains("slots"), "{e}");
}

#[test]
fn load_reads_a_file_and_reports_a_missing_one() {
    let dir = std::env::temp_dir().join(format!("th_graph_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("graph.toml");
    std::fs::write(&p, BUILTIN_GRAPH).unwrap();
    assert_eq!(
        &Graph::load(p.to_str().unwrap()).unwrap(),
        Graph::builtin().unwrap()
    );
    assert_eq!(&Graph::load("").unwrap(), Graph::builtin().unwrap());
    let e = Graph::load(dir.join("none.toml").to_str().unwrap()).unwrap_err();
    assert!(e.to_string().contains("cannot read"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
