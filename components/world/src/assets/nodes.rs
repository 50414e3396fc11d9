//! The node walk shared by the loader and [`list_nodes`]: which nodes a [`CategoryMapping`]
//! ignores, maps to an object or a structure class, or leaves as parts of a mapped ancestor.
//!
//! Per node, in this order: inside an ignored node everything is ignored; outside a mapped object,
//! an `[[ignore]]` match ignores the node and its subtree; a rule with `class = "none"` leaves the
//! node unlabelled; a structure class (wall, floor, ceiling, door_frame, step) labels the subtree
//! without an instance, or is a part inside an object; an object class starts an instance, unless
//! the node is inside an object of the same class (then it is a part of that). Unnamed nodes are
//! matched by their mesh's name.

use super::gltf_read::{node_matrix, Doc, NodeTransform};
use super::mapping::Decision;
use super::{gltf_read, AssetError, CategoryMapping};
use std::path::Path;
use th_types::ObjectClass;

/// Deepest node hierarchy accepted.
const MAX_DEPTH: usize = 64;

/// What the mapping made of one node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeVerdict {
    /// Starts an object instance of this class.
    Object(ObjectClass),
    /// Labels its subtree with this structure class, without an instance.
    Structure(ObjectClass),
    /// Contributes no geometry (it or an ancestor matched an `[[ignore]]` pattern).
    Ignored,
    /// Part of a mapped ancestor of this class.
    Inherited(ObjectClass),
    /// No class.
    Unmapped,
}

impl NodeVerdict {
    /// The class its triangles get (`None` for ignored and unmapped nodes).
    pub fn class(self) -> Option<ObjectClass> {
        match self {
            NodeVerdict::Object(c) | NodeVerdict::Structure(c) | NodeVerdict::Inherited(c) => Some(c),
            NodeVerdict::Ignored | NodeVerdict::Unmapped => None,
        }
    }
}

impl std::fmt::Display for NodeVerdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NodeVerdict::Object(_) => "object",
            NodeVerdict::Structure(_) => "structure",
            NodeVerdict::Ignored => "ignored",
            NodeVerdict::Inherited(_) => "part",
            NodeVerdict::Unmapped => "unmapped",
        })
    }
}

/// One node of a scene as the mapping sees it (`trihelper scene --list-nodes`).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeReport {
    /// Names from the scene root down to this node, joined by '/'; an unnamed node is `#<index>`.
    pub path: String,
    /// Triangles of the node's own mesh (degenerate ones included, descendants not).
    pub triangles: usize,
    pub verdict: NodeVerdict,
    /// The pattern that decided (for a part: the mapped ancestor's; for an ignored descendant: the
    /// ignored ancestor's).
    pub rule: Option<String>,
}

/// The mapping state a node hands to its children.
#[derive(Debug, Clone)]
pub(super) enum Owner {
    Free,
    /// Inside the subtree of node `node`, which the `[[ignore]]` entry `pattern` matched.
    Ignored {
        pattern: String,
        node: usize,
    },
    Structure(ObjectClass, String),
    /// `seq` is the visit number of the node that started the instance.
    Object(ObjectClass, String, usize),
}

/// One visited node.
pub(super) struct Visit<'d> {
    pub index: usize,
    pub node: &'d gltf::json::Node,
    pub world: NodeTransform,
    pub path: &'d str,
    pub verdict: NodeVerdict,
    /// The state the node's geometry is labelled by (and its children inherit).
    pub owner: &'d Owner,
    /// The pattern that decided the verdict.
    pub rule: Option<&'d str>,
}

/// Visits the nodes of the default scene (or the first; without scenes, all root nodes) in
/// pre-order, children in file order. `paths` builds [`Visit::path`] (otherwise empty).
pub(super) fn walk(
    doc: &Doc,
    mapping: &CategoryMapping,
    paths: bool,
    mut f: impl FnMut(Visit<'_>) -> Result<(), String>,
) -> Result<(), String> {
    let root = &doc.root;
    let roots: Vec<usize> = match (&root.scene, root.scenes.first()) {
        (Some(s), _) => root
            .scenes
            .get(s.value())
            .ok_or_else(|| format!("default scene {} does not exist", s.value()))?
            .nodes
            .iter()
            .map(|n| n.value())
            .collect(),
        (None, Some(s)) => s.nodes.iter().map(|n| n.value()).collect(),
        (None, None) => {
            let mut child = vec![false; root.nodes.len()];
            for c in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                if let Some(x) = child.get_mut(c.value()) {
                    *x = true;
                }
            }
            (0..root.nodes.len()).filter(|&i| !child[i]).collect()
        }
    };
    let mut seen = vec![false; root.nodes.len()];
    // (node, depth, parent world, parent owner, parent path)
    let mut stack: Vec<(usize, usize, NodeTransform, Owner, String)> = roots
        .into_iter()
        .rev()
        .map(|i| (i, 0, NodeTransform::identity(), Owner::Free, String::new()))
        .collect();
    let mut seq = 0;
    while let Some((i, depth, parent, owner, parent_path)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Err(format!("node hierarchy deeper than {MAX_DEPTH} (a cycle?)"));
        }
        let node = root
            .nodes
            .get(i)
            .ok_or_else(|| format!("node {i} does not exist"))?;
        if std::mem::replace(&mut seen[i], true) {
            return Err(format!(
                "node {i} is reached twice (a cycle, or a node with two parents); glTF nodes must form trees"
            ));
        }
        let world = parent * node_matrix(node);
        let name = node.name.as_deref().or_else(|| {
            node.mesh
                .and_then(|m| root.meshes.get(m.value()))
                .and_then(|m| m.name.as_deref())
        });
        let (verdict, owner, rule) = decide(mapping, name, owner, seq, i);
        let path = if paths {
            let own = node.name.clone().unwrap_or_else(|| format!("#{i}"));
            match parent_path.is_empty() {
                true => own,
                false => format!("{parent_path}/{own}"),
            }
        } else {
            String::new()
        };
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), depth + 1, world, owner.clone(), path.clone()));
        }
        f(Visit {
            index: i,
            node,
            world,
            path: &path,
            verdict,
            owner: &owner,
            rule: rule.as_deref(),
        })?;
        seq += 1;
    }
    Ok(())
}

/// The verdict of node `node` named `name` under the parent state `p`, the state it passes on,
/// and the pattern that decided.
fn decide(
    mapping: &CategoryMapping,
    name: Option<&str>,
    p: Owner,
    seq: usize,
    node: usize,
) -> (NodeVerdict, Owner, Option<String>) {
    let inherit = |p: Owner| match &p {
        Owner::Free => (NodeVerdict::Unmapped, p, None),
        Owner::Ignored { pattern, .. } => (NodeVerdict::Ignored, p.clone(), Some(pattern.clone())),
        Owner::Structure(c, r) | Owner::Object(c, r, _) => {
            (NodeVerdict::Inherited(*c), p.clone(), Some(r.clone()))
        }
    };
    if matches!(p, Owner::Ignored { .. }) {
        return inherit(p);
    }
    let Some(name) = name else { return inherit(p) };
    let in_object = matches!(p, Owner::Object(..));
    match mapping.decide(name, !in_object) {
        Decision::Ignore(pat) => (
            NodeVerdict::Ignored,
            Owner::Ignored {
                pattern: pat.to_string(),
                node,
            },
            Some(pat.to_string()),
        ),
        Decision::None => inherit(p),
        Decision::Rule(r) => {
            let rule = r.pattern.clone();
            match r.class {
                ObjectClass::None => (NodeVerdict::Unmapped, Owner::Free, Some(rule)),
                c if is_structure(c) => match p {
                    Owner::Object(..) => inherit(p),
                    _ => (
                        NodeVerdict::Structure(c),
                        Owner::Structure(c, rule.clone()),
                        Some(rule),
                    ),
                },
                c => match p {
                    Owner::Object(pc, ..) if pc == c => inherit(p),
                    _ => (
                        NodeVerdict::Object(c),
                        Owner::Object(c, rule.clone(), seq),
                        Some(rule),
                    ),
                },
            }
        }
    }
}

/// Classes that label triangles without making an instance.
pub fn is_structure(c: ObjectClass) -> bool {
    use ObjectClass as O;
    matches!(c, O::Wall | O::Floor | O::Ceiling | O::DoorFrame | O::Step)
}

/// Every node of the scene with its verdict under `mapping`, in pre-order.
pub fn list_nodes(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    mapping: &CategoryMapping,
) -> Result<Vec<NodeReport>, AssetError> {
    let gerr = |reason: String| AssetError::Gltf {
        what: name.to_string(),
        reason,
    };
    let doc = gltf_read::open(bytes, base_dir, name)?;
    let mut out = Vec::new();
    walk(&doc, mapping, true, |v| {
        let mut triangles = 0;
        if let Some(m) = v.node.mesh {
            let mesh = doc
                .root
                .meshes
                .get(m.value())
                .ok_or_else(|| format!("node {}: mesh {} does not exist", v.index, m.value()))?;
            for p in &mesh.primitives {
                triangles += doc.primitive(p)?.map_or(0, |g| g.triangles.len());
            }
        }
        out.push(NodeReport {
            path: v.path.to_string(),
            triangles,
            verdict: v.verdict,
            rule: v.rule.map(str::to_string),
        });
        Ok(())
    })
    .map_err(gerr)?;
    Ok(out)
}

/// [`list_nodes`] of a `.gltf`/`.glb` file.
pub fn list_nodes_file(path: &Path, mapping: &CategoryMapping) -> Result<Vec<NodeReport>, AssetError> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    list_nodes(&bytes, path.parent(), &name, mapping)
}
