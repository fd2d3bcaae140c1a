//! The feature layout a network reads: which column of the node, edge and global feature
//! vectors holds what. It extends the compiler's predicate columns
//! ([`gasp_compiler::analysis::layout`]) with the object types and the goal-aware spatial
//! features of the paper, and it is what a checkpoint records so a model is only ever fed the
//! layout it was trained on.
//!
//! Node features, in order (the paper's `x_i = [s_i; rel_i; dist_i; tgt_i]`):
//! - `s_i`: one column per domain type (the object is of that type), one per domain constant
//!   (the object is that constant), the unary predicate columns (state, then goal), and, for
//!   a spatial domain, `x`, `y` and `no-coordinates`;
//! - `rel_i`, `dist_i`: the offset `(dx, dy)` to the goal cell, the distance and the angle
//!   (scaled by the grid's side, or in cells up to a horizon: [`super::Offsets`]);
//! - `tgt_i`: per target slot, `done` and the same four descriptors towards the target's
//!   cell. The slots hold the targets whose goal atom does not hold yet, nearest the agent
//!   first, re-chosen in every state ([`super::Grid::open_targets`]); a slot with no target
//!   left for it reads done and zeros, so a problem may have any number of targets.
//!
//! Edge features are the binary (and star) predicate columns; global features the nullary
//! ones.
//!
//! Rationale: a domain's constants get an identity column each because nothing else need
//! tell them apart: droneworld_scan's headings `north` ... `west` are objects of one type in
//! no binary fact, so without it two states that differ only in which of them holds
//! `drone-to` would be the same graph up to renaming nodes, and no network could tell them
//! apart. A problem's own objects need no such column: the domain cannot name them, so a
//! policy that generalizes across problems must not depend on which is which.

use gasp_compiler::analysis::layout::{columns, Column, Scope};
use gasp_compiler::Domain;

use super::spatial::SpatialConfig;

/// How the graph of a state is built (see [`super::encode`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraphMode {
    /// An edge only between objects related by a fact.
    Sparse,
    /// An edge for every ordered pair of objects (self-pairs included), facts as features.
    Full,
}

impl GraphMode {
    pub fn name(self) -> &'static str {
        match self {
            GraphMode::Sparse => "sparse",
            GraphMode::Full => "full",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GraphConfig {
    pub mode: GraphMode,
    /// Goal channels and the goal-aware spatial features (the paper's ablation turns them off).
    pub goal_aware: bool,
    /// Offsets and distances to the goal and the targets measured in cells and capped at this
    /// many, instead of the paper's division by the grid's side (see [`super::Offsets`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<u32>,
}

impl Default for GraphConfig {
    fn default() -> Self {
        GraphConfig {
            mode: GraphMode::Sparse,
            goal_aware: true,
            horizon: None,
        }
    }
}

/// How the node feature of a domain constant's identity is named: `const:NAME`.
pub const CONSTANT_PREFIX: &str = "const:";

/// Spatial node features per target slot: done, dx, dy, distance, angle.
pub const TARGET_FEATURES: usize = 5;

#[derive(Clone, Debug)]
pub struct FeatureLayout {
    pub config: GraphConfig,
    pub domain: String,
    pub(super) spatial: Option<SpatialConfig>,
    /// Per predicate and per channel (0 state, 1 goal): its node / global column.
    pub(super) node_column: Vec<[Option<usize>; 2]>,
    pub(super) global_column: Vec<[Option<usize>; 2]>,
    /// Per predicate and channel: (edge column, source position, target position).
    pub(super) edge_columns: Vec<[Vec<(usize, usize, usize)>; 2]>,
    pub(super) types: usize,
    /// The domain's constants, the first objects of every problem.
    pub(super) constants: usize,
    pub node_width: usize,
    pub edge_width: usize,
    pub global_width: usize,
    feature_names: [Vec<String>; 3],
}

impl FeatureLayout {
    /// The layout of `domain`: `layout` is the compiled domain's column table, or `None` to
    /// compute the same table at run time (for interpreted domains).
    pub fn new(
        domain: &Domain,
        layout: Option<&[Column]>,
        spatial: Option<SpatialConfig>,
        config: GraphConfig,
    ) -> FeatureLayout {
        let computed;
        let all = match layout {
            Some(l) => l,
            None => {
                computed = columns(domain, &domain.static_predicates());
                &computed
            }
        };
        let columns: Vec<Column> = all
            .iter()
            .filter(|c| config.goal_aware || !c.goal)
            .copied()
            .collect();
        let np = domain.predicates.len();
        let mut node_column = vec![[None; 2]; np];
        let mut global_column = vec![[None; 2]; np];
        let mut edge_columns: Vec<[Vec<(usize, usize, usize)>; 2]> =
            vec![[Vec::new(), Vec::new()]; np];
        let types = domain.types.len();
        let mut names: [Vec<String>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        names[0].extend(domain.types.iter().map(|t| format!("type:{}", t.name)));
        names[0].extend(
            domain
                .constants
                .iter()
                .map(|c| format!("{CONSTANT_PREFIX}{}", c.name)),
        );
        let mut counts = [0usize; 3];
        for c in &columns {
            let channel = usize::from(c.goal);
            let pred = &domain.predicates[c.predicate].name;
            let prefix = if c.goal { "goal:" } else { "" };
            match c.scope {
                Scope::Node => {
                    node_column[c.predicate][channel] = Some(counts[0]);
                    counts[0] += 1;
                    names[0].push(format!("{prefix}{pred}"));
                }
                Scope::Edge => {
                    edge_columns[c.predicate][channel].push((counts[1], c.source, c.target));
                    counts[1] += 1;
                    names[1].push(format!("{prefix}{pred}[{}->{}]", c.source, c.target));
                }
                Scope::Global => {
                    global_column[c.predicate][channel] = Some(counts[2]);
                    counts[2] += 1;
                    names[2].push(format!("{prefix}{pred}"));
                }
            }
        }
        if let Some(s) = &spatial {
            names[0].extend(["x", "y", "no-coordinates"].map(String::from));
            if config.goal_aware {
                names[0].extend(
                    ["goal:dx", "goal:dy", "goal:distance", "goal:angle"].map(String::from),
                );
                for t in 0..s.targets.as_ref().map_or(0, |t| t.slots) {
                    for f in ["done", "dx", "dy", "distance", "angle"] {
                        names[0].push(format!("target{t}:{f}"));
                    }
                }
            }
        }
        FeatureLayout {
            config,
            domain: domain.name.clone(),
            spatial,
            node_column,
            global_column,
            edge_columns,
            types,
            constants: domain.constants.len(),
            node_width: names[0].len(),
            edge_width: names[1].len(),
            global_width: names[2].len(),
            feature_names: names,
        }
    }

    /// The node, edge and global feature widths, as [`super::Batch::new`] takes them.
    pub fn widths(&self) -> (usize, usize, usize) {
        (self.node_width, self.edge_width, self.global_width)
    }

    /// The names of the node, edge and global features, in column order: two layouts are
    /// interchangeable exactly when these (and the graph mode) agree.
    pub fn feature_names(&self) -> &[Vec<String>; 3] {
        &self.feature_names
    }

    /// The domain's constants: nodes `0..constants()` of every graph.
    pub fn constants(&self) -> usize {
        self.constants
    }

    /// First node column of the constants' identities.
    pub(super) fn constant_base(&self) -> usize {
        self.types
    }

    /// First node column of the unary predicates.
    pub(super) fn predicate_base(&self) -> usize {
        self.types + self.constants
    }

    /// First node column of the spatial features (`x`), if the domain has a sidecar.
    pub(super) fn spatial_base(&self) -> Option<usize> {
        self.spatial
            .as_ref()
            .map(|_| self.predicate_base() + self.node_column.iter().flatten().flatten().count())
    }
}
