//! What a mapping's `[[ignore]]` entries removed from a glTF scene: each node an entry matched,
//! with the triangles its subtree declares. An entry that matches a root or grouping node drops
//! everything below it (IFC exports put the whole building under the site node, so
//! `pattern = "IfcSite*"` removes all of it): the loader names the entries and nodes when they
//! removed every triangle ([`super::AssetError::AllIgnored`]) or more than
//! [`IGNORED_WARN_FRACTION`] of them ([`IgnoreReport::warning`]).

use std::collections::HashMap;

/// Share of a scene's triangles its ignore entries may remove before the loader warns.
pub const IGNORED_WARN_FRACTION: f64 = 0.9;

/// How many matched nodes a message names (the largest removals first).
const NAMED: usize = 3;

/// One node an `[[ignore]]` entry matched.
#[derive(Debug, Clone, PartialEq)]
pub struct IgnoredNode {
    /// The node's name (its mesh's name when it has none; `#<index>` when neither has one).
    pub node: String,
    /// The entry's pattern.
    pub pattern: String,
    /// Triangles the node and its descendants declare (degenerate and doubled ones included).
    pub triangles: usize,
}

/// What the ignore entries removed from one scene, and what they left.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IgnoreReport {
    /// In file order (pre-order of the node walk).
    pub ignored: Vec<IgnoredNode>,
    /// Triangles of the nodes not ignored, before the loader's clean-up.
    pub kept: usize,
    /// Node index → position in `ignored`.
    by_node: HashMap<usize, usize>,
}

impl IgnoreReport {
    /// Counts `triangles` of a node inside the subtree of node `origin`, which `pattern` matched;
    /// `name` names `origin` (asked for on its first visit only).
    pub(super) fn add(
        &mut self,
        origin: usize,
        pattern: &str,
        triangles: usize,
        name: impl FnOnce() -> String,
    ) {
        let k = *self.by_node.entry(origin).or_insert_with(|| {
            self.ignored.push(IgnoredNode {
                node: name(),
                pattern: pattern.to_string(),
                triangles: 0,
            });
            self.ignored.len() - 1
        });
        self.ignored[k].triangles += triangles;
    }

    /// Triangles the ignore entries removed.
    pub fn dropped(&self) -> usize {
        self.ignored.iter().map(|n| n.triangles).sum()
    }

    /// The removed share of all triangles (0 for a scene without any).
    pub fn dropped_fraction(&self) -> f64 {
        let (d, total) = (self.dropped(), self.dropped() + self.kept);
        if total == 0 {
            0.0
        } else {
            d as f64 / total as f64
        }
    }

    /// The largest removals: which pattern matched which node, and how many triangles went.
    pub fn summary(&self) -> String {
        let mut by_size: Vec<&IgnoredNode> = self.ignored.iter().collect();
        by_size.sort_by_key(|n| std::cmp::Reverse(n.triangles));
        let mut parts: Vec<String> = by_size
            .iter()
            .take(NAMED)
            .map(|n| {
                format!(
                    "[[ignore]] pattern {:?} matched node {:?} ({} triangles)",
                    n.pattern, n.node, n.triangles
                )
            })
            .collect();
        if by_size.len() > NAMED {
            let rest = &by_size[NAMED..];
            parts.push(format!(
                "{} more node(s) ({} triangles)",
                rest.len(),
                rest.iter().map(|n| n.triangles).sum::<usize>()
            ));
        }
        parts.join("; ")
    }

    /// The warning for a scene `what` whose ignore entries removed more than
    /// [`IGNORED_WARN_FRACTION`] of its triangles (and not all: that is an error), or `None`.
    pub fn warning(&self, what: &str) -> Option<String> {
        let f = self.dropped_fraction();
        (self.kept > 0 && f > IGNORED_WARN_FRACTION).then(|| {
            format!(
                "scene {what}: the mapping's [[ignore]] entries removed {} of its {} triangles ({:.0} %): {}; \
                 if that is not intended, narrow the pattern or add an `except`, and see what each node gets \
                 with `trihelper scene --list-nodes --scene FILE`",
                self.dropped(),
                self.dropped() + self.kept,
                100.0 * f,
                self.summary()
            )
        })
    }
}
