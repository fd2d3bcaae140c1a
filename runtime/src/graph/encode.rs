//! From a problem and a state to a graph: objects are nodes (the domain's constants first,
//! each with its identity column), facts fill the feature columns of a [`FeatureLayout`],
//! and goal atoms fill the goal channels.
//!
//! Rationale: everything that does not change from state to state (object types, static
//! facts, goal channels, coordinates and goal offsets, and in sparse mode the edges of static
//! and goal facts) is laid out once per problem in a [`ProblemGraph`]; encoding a state copies
//! it and adds the fluent atoms, so a GBFS-GNN evaluation pays only for what moves.

use std::collections::HashMap;

use gasp_compiler::{excerpt, Domain, GroundAtomRef, ObjectId, Problem};

use super::layout::{FeatureLayout, GraphMode, SpatialScale};
use super::spatial::{Grid, GridError};

/// One state's graph. Features are item-major: node `i`'s features are
/// `node_x[i * node_width..][..node_width]`, and likewise for edges.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    pub nodes: usize,
    pub node_x: Vec<f32>,
    pub src: Vec<u32>,
    pub dst: Vec<u32>,
    pub edge_x: Vec<f32>,
    pub global_x: Vec<f32>,
}

impl Graph {
    pub fn edges(&self) -> usize {
        self.src.len()
    }
}

/// The state-independent part of a problem's graphs.
#[derive(Clone, Debug)]
pub struct ProblemGraph {
    base: Graph,
    /// Sparse mode: the edge of each ordered object pair that has one.
    pairs: HashMap<(u32, u32), u32>,
    grid: Option<Grid>,
    static_predicates: Vec<bool>,
}

/// Most edges one graph may have (the edge index is 32 bits).
const MAX_EDGES: usize = u32::MAX as usize;

#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("a graph of {objects} objects in full mode has {edges} edges, more than {MAX_EDGES}")]
    TooLarge { objects: usize, edges: u128 },
    #[error("the layout is for domain `{}`, not `{}`", excerpt(.layout), excerpt(.domain))]
    WrongDomain { layout: String, domain: String },
}

/// The edge count of a full-mode graph of `objects` objects (every ordered pair, self-pairs
/// included), refused beyond 32-bit edge ids.
pub(super) fn full_edges(objects: usize) -> Result<usize, GraphError> {
    let edges = (objects as u128) * (objects as u128);
    if edges > MAX_EDGES as u128 {
        return Err(GraphError::TooLarge { objects, edges });
    }
    Ok(edges as usize)
}

impl ProblemGraph {
    pub fn new(
        layout: &FeatureLayout,
        domain: &Domain,
        problem: &Problem,
    ) -> Result<ProblemGraph, GraphError> {
        if layout.domain != domain.name {
            return Err(GraphError::WrongDomain {
                layout: layout.domain.clone(),
                domain: domain.name.clone(),
            });
        }
        let n = problem.objects.len();
        let mut grid = layout
            .spatial
            .as_ref()
            .map(|s| Grid::new(s, problem))
            .transpose()?;
        if let Some(grid) = &mut grid {
            let cells: Vec<ObjectId> = grid
                .goal_cell
                .iter()
                .chain(grid.target_cells.iter().flatten())
                .copied()
                .collect();
            grid.lay_paths(&layout.entries, problem, &cells);
        }
        let mut base = Graph {
            nodes: n,
            node_x: vec![0.0; n * layout.node_width],
            src: Vec::new(),
            dst: Vec::new(),
            edge_x: Vec::new(),
            global_x: vec![0.0; layout.global_width],
        };
        if layout.config.mode == GraphMode::Full {
            let edges = full_edges(n)?;
            base.src.reserve_exact(edges);
            base.dst.reserve_exact(edges);
            for a in 0..n as u32 {
                for b in 0..n as u32 {
                    base.src.push(a);
                    base.dst.push(b);
                }
            }
            base.edge_x = vec![0.0; n * n * layout.edge_width];
        }
        for (i, o) in problem.objects.iter().enumerate() {
            let x = &mut base.node_x[i * layout.node_width..][..layout.node_width];
            for (t, is_of) in x[..layout.types].iter_mut().enumerate() {
                if domain.is_of(&o.types, &[t]) {
                    *is_of = 1.0;
                }
            }
            if i < layout.constants {
                x[layout.constant_base() + i] = 1.0;
            }
        }
        let static_predicates = domain.static_predicates();
        let none = HashMap::new();
        let mut pairs = HashMap::new();
        for atom in problem
            .init
            .iter()
            .filter(|a| static_predicates[a.predicate])
        {
            set(layout, &mut base, &none, &mut pairs, atom, 0);
        }
        if layout.config.goal_aware {
            for lit in problem.goal.iter().filter(|l| l.positive) {
                set(layout, &mut base, &none, &mut pairs, (&lit.atom).into(), 1);
            }
        }
        sort_edges(&mut base, 0, layout.edge_width);
        if layout.config.mode == GraphMode::Sparse {
            pairs = base
                .src
                .iter()
                .zip(&base.dst)
                .enumerate()
                .map(|(e, (&a, &b))| ((a, b), e as u32))
                .collect();
        }
        let mut graph = ProblemGraph {
            base,
            pairs,
            grid,
            static_predicates,
        };
        if let (Some(grid), Some(at)) = (&graph.grid, layout.spatial_columns()) {
            let w = layout.node_width;
            for (i, c) in grid.coords.iter().enumerate() {
                let x = &mut graph.base.node_x[i * w..][..w];
                match (c, at.coordinates) {
                    (Some((cx, cy)), Some(xy)) => {
                        x[xy] = *cx;
                        x[xy + 1] = *cy;
                    }
                    (Some(_), None) => {}
                    (None, _) => x[at.no_coordinates] = 1.0,
                }
                if layout.config.goal_aware {
                    let goal = &mut x[at.goal..][..at.descriptors];
                    grid.describe(layout.config.spatial, i, grid.goal_cell, goal);
                }
            }
        }
        Ok(graph)
    }

    pub fn nodes(&self) -> usize {
        self.base.nodes
    }

    /// The state-independent part of every state's graph: its edges are the first edges of
    /// every state's graph, in the same order, and a state's own edges follow them sorted by
    /// (source, target).
    pub fn base(&self) -> &Graph {
        &self.base
    }

    /// The graph of the state whose true fluent atoms are `atoms` (static atoms are ignored:
    /// they are already in).
    pub fn encode<'a, A: Into<GroundAtomRef<'a>>>(
        &self,
        layout: &FeatureLayout,
        atoms: impl IntoIterator<Item = A>,
    ) -> Graph {
        let atoms: Vec<GroundAtomRef<'a>> = atoms
            .into_iter()
            .map(Into::into)
            .filter(|a| !self.static_predicates[a.predicate])
            .collect();
        let added = match layout.config.mode {
            GraphMode::Full => 0,
            GraphMode::Sparse => atoms
                .iter()
                .map(|a| layout.edge_columns[a.predicate][0].len())
                .sum(),
        };
        let mut g = Graph {
            nodes: self.base.nodes,
            node_x: self.base.node_x.clone(),
            src: with_room(&self.base.src, added),
            dst: with_room(&self.base.dst, added),
            edge_x: with_room(&self.base.edge_x, added * layout.edge_width),
            global_x: self.base.global_x.clone(),
        };
        let mut dynamic_pairs: HashMap<(u32, u32), u32> = HashMap::new();
        let mut targets_done: Vec<ObjectId> = Vec::new();
        let mut target_cells: Vec<(ObjectId, ObjectId)> = Vec::new();
        let mut agent = None;
        let targets = layout.spatial.as_ref().and_then(|s| s.targets.as_ref());
        for atom in atoms {
            set(layout, &mut g, &self.pairs, &mut dynamic_pairs, atom, 0);
            if let Some(grid) = &self.grid {
                agent = agent.or_else(|| grid.agent_cell(atom));
                if let Some(t) = targets {
                    if atom.predicate == t.predicate {
                        targets_done.push(atom.args[t.object]);
                    }
                    if atom.predicate == t.located_by {
                        target_cells.push((atom.args[t.located_object], atom.args[t.located_cell]));
                    }
                }
            }
        }
        sort_edges(&mut g, self.base.edges(), layout.edge_width);
        let stepping = matches!(layout.config.spatial, SpatialScale::Cells { .. });
        if let (Some(grid), Some(at), true, true, Some(agent)) = (
            &self.grid,
            layout.spatial_columns(),
            layout.config.goal_aware,
            stepping,
            agent,
        ) {
            if let Some(goal) = grid.goal_cell {
                let column = at.goal + at.descriptors - 1;
                let steps = grid.steps(agent, goal);
                for (next, step) in steps.chain(grid.heading_steps(agent, goal, &layout.headings)) {
                    g.node_x[next * layout.node_width + column] = step;
                }
            }
        }
        if let (Some(grid), Some(at), true, Some(t)) = (
            &self.grid,
            layout.spatial_columns(),
            layout.config.goal_aware,
            targets,
        ) {
            let open = grid.open_targets(
                agent,
                |target| targets_done.contains(&target),
                |i| {
                    if self.static_predicates[t.located_by] {
                        grid.target_cells[i]
                    } else {
                        target_cells
                            .iter()
                            .find(|&&(o, _)| o == grid.targets[i])
                            .map(|&(_, c)| c)
                    }
                },
            );
            let w = layout.node_width;
            for slot in 0..t.slots {
                let (done, cell) = match open.get(slot) {
                    None => (1.0, None),
                    Some(&cell) => (0.0, cell),
                };
                let first = at.target(slot);
                for i in 0..grid.coords.len() {
                    let x = &mut g.node_x[i * w + first..][..1 + at.descriptors];
                    x[0] = done;
                    grid.describe(layout.config.spatial, i, cell, &mut x[1..]);
                }
                if let (true, Some(agent), Some(cell)) = (stepping, agent, cell) {
                    let steps = grid.steps(agent, cell);
                    for (next, step) in
                        steps.chain(grid.heading_steps(agent, cell, &layout.headings))
                    {
                        g.node_x[next * w + first + at.descriptors] = step;
                    }
                }
            }
        }
        g
    }
}

/// A copy of `v` with room for `extra` more items, so that adding them does not double its
/// allocation.
fn with_room<T: Copy>(v: &[T], extra: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + extra);
    out.extend_from_slice(v);
    out
}

/// Sets the feature of `atom` in `channel` of `graph`. In sparse mode an edge is looked up in
/// `fixed` (the problem's edges), then in `pairs`, and added to both `graph` and `pairs` if
/// in neither.
fn set(
    layout: &FeatureLayout,
    graph: &mut Graph,
    fixed: &HashMap<(u32, u32), u32>,
    pairs: &mut HashMap<(u32, u32), u32>,
    atom: GroundAtomRef<'_>,
    channel: usize,
) {
    let p = atom.predicate;
    if let Some(c) = layout.global_column[p][channel] {
        graph.global_x[c] = 1.0;
    }
    if let Some(c) = layout.node_column[p][channel] {
        graph.node_x[atom.args[0] * layout.node_width + layout.predicate_base() + c] = 1.0;
    }
    let n = graph.nodes as u32;
    for &(c, s, t) in &layout.edge_columns[p][channel] {
        let pair = (atom.args[s] as u32, atom.args[t] as u32);
        let edge = match layout.config.mode {
            GraphMode::Full => pair.0 * n + pair.1,
            GraphMode::Sparse => match fixed.get(&pair).or_else(|| pairs.get(&pair)) {
                Some(&e) => e,
                None => {
                    let e = graph.src.len() as u32;
                    graph.src.push(pair.0);
                    graph.dst.push(pair.1);
                    graph
                        .edge_x
                        .extend(std::iter::repeat(0.0).take(layout.edge_width));
                    pairs.insert(pair, e);
                    e
                }
            },
        };
        graph.edge_x[edge as usize * layout.edge_width + c] = 1.0;
    }
}

/// Sorts the edges from `start` on by (source, target), so that a graph's edge order (and the
/// order of every sum over edges) depends on the facts, not on the order they were listed in.
fn sort_edges(graph: &mut Graph, start: usize, width: usize) {
    let mut order: Vec<usize> = (start..graph.edges()).collect();
    order.sort_unstable_by_key(|&e| (graph.src[e], graph.dst[e]));
    if order.iter().enumerate().all(|(i, &e)| e == start + i) {
        return;
    }
    let src: Vec<u32> = order.iter().map(|&e| graph.src[e]).collect();
    let dst: Vec<u32> = order.iter().map(|&e| graph.dst[e]).collect();
    let x: Vec<f32> = order
        .iter()
        .flat_map(|&e| graph.edge_x[e * width..(e + 1) * width].iter().copied())
        .collect();
    graph.src[start..].copy_from_slice(&src);
    graph.dst[start..].copy_from_slice(&dst);
    graph.edge_x[start * width..].copy_from_slice(&x);
}
