//! Many graphs as one block-diagonal batch: node, edge and global features side by side as
//! matrices (one column per item, see [`crate::nn`]), edge endpoints renumbered into the
//! batch, and segment indices saying which graph each node and edge belongs to.
//!
//! Also the applicable actions of each state, as the policy scores them.

use std::sync::Arc;

use nalgebra::DMatrix;

use gasp_compiler::Domain;

use super::encode::Graph;

#[derive(Clone, Debug)]
pub struct Batch {
    pub graphs: usize,
    pub nodes: usize,
    pub edges: usize,
    /// `node_width x nodes`, `edge_width x edges`, `global_width x graphs`.
    pub node_x: DMatrix<f32>,
    pub edge_x: DMatrix<f32>,
    pub global_x: DMatrix<f32>,
    pub src: Arc<[u32]>,
    pub dst: Arc<[u32]>,
    pub node_graph: Arc<[u32]>,
    pub edge_graph: Arc<[u32]>,
    /// The first node of each graph, and the node count at the end.
    pub node_offsets: Vec<u32>,
}

impl Batch {
    pub fn new(graphs: &[&Graph], widths: (usize, usize, usize)) -> Batch {
        let (wn, we, wg) = widths;
        let nodes: usize = graphs.iter().map(|g| g.nodes).sum();
        let edges: usize = graphs.iter().map(|g| g.edges()).sum();
        let mut node_x = Vec::with_capacity(nodes * wn);
        let mut edge_x = Vec::with_capacity(edges * we);
        let mut global_x = Vec::with_capacity(graphs.len() * wg);
        let (mut src, mut dst) = (Vec::with_capacity(edges), Vec::with_capacity(edges));
        let (mut node_graph, mut edge_graph) =
            (Vec::with_capacity(nodes), Vec::with_capacity(edges));
        let mut node_offsets = Vec::with_capacity(graphs.len() + 1);
        let mut offset = 0u32;
        for (gi, g) in graphs.iter().enumerate() {
            node_offsets.push(offset);
            node_x.extend_from_slice(&g.node_x);
            edge_x.extend_from_slice(&g.edge_x);
            global_x.extend_from_slice(&g.global_x);
            src.extend(g.src.iter().map(|&s| s + offset));
            dst.extend(g.dst.iter().map(|&d| d + offset));
            node_graph.extend(std::iter::repeat(gi as u32).take(g.nodes));
            edge_graph.extend(std::iter::repeat(gi as u32).take(g.edges()));
            offset += g.nodes as u32;
        }
        node_offsets.push(offset);
        Batch {
            graphs: graphs.len(),
            nodes,
            edges,
            node_x: DMatrix::from_vec(wn, nodes, node_x),
            edge_x: DMatrix::from_vec(we, edges, edge_x),
            global_x: DMatrix::from_vec(wg, graphs.len(), global_x),
            src: src.into(),
            dst: dst.into(),
            node_graph: node_graph.into(),
            edge_graph: edge_graph.into(),
            node_offsets,
        }
    }
}

/// What an action is, independent of its arguments: its schema (one-hot) and the predicates
/// its schema adds and deletes (multi-hot; the predicate's arity gives the scope: global,
/// node or edge).
#[derive(Clone, Debug)]
pub struct ActionLayout {
    pub schemas: usize,
    pub width: usize,
    pub max_arity: usize,
    features: Vec<Vec<f32>>,
    feature_names: Vec<String>,
}

impl ActionLayout {
    pub fn new(domain: &Domain) -> ActionLayout {
        let (s, p) = (domain.schemas.len(), domain.predicates.len());
        let width = s + 2 * p;
        let features = domain
            .schemas
            .iter()
            .enumerate()
            .map(|(i, schema)| {
                let mut f = vec![0.0; width];
                f[i] = 1.0;
                for a in &schema.add {
                    f[s + a.predicate] = 1.0;
                }
                for d in &schema.delete {
                    f[s + p + d.predicate] = 1.0;
                }
                f
            })
            .collect();
        let mut feature_names: Vec<String> = domain
            .schemas
            .iter()
            .map(|x| format!("schema:{}", x.name))
            .collect();
        for kind in ["adds", "deletes"] {
            feature_names.extend(
                domain
                    .predicates
                    .iter()
                    .map(|x| format!("{kind}:{}", x.name)),
            );
        }
        ActionLayout {
            schemas: s,
            width,
            max_arity: domain
                .schemas
                .iter()
                .map(|x| x.params.len())
                .max()
                .unwrap_or(0),
            features,
            feature_names,
        }
    }

    pub fn feature_names(&self) -> &[String] {
        &self.feature_names
    }
}

/// A ground action as the policy sees it: its schema and argument objects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ActionRef {
    pub schema: usize,
    pub args: Vec<u32>,
}

impl ActionRef {
    /// Ground action `a` of an interpreted task.
    pub fn of_task(task: &crate::Task, a: crate::ActionId) -> ActionRef {
        ActionRef {
            schema: task.actions.schema[a as usize] as usize,
            args: task.actions.args.row(a as usize).to_vec(),
        }
    }
}

/// The applicable actions of every state of a batch.
#[derive(Clone, Debug)]
pub struct ActionBatch {
    pub actions: usize,
    /// Per action: its state (graph) in the batch.
    pub state: Arc<[u32]>,
    /// `width x actions`.
    pub x: DMatrix<f32>,
    /// Per argument position k: the actions with a k-th argument, and that argument's node in
    /// the batch.
    pub args: Vec<(Arc<[u32]>, Arc<[u32]>)>,
}

impl ActionBatch {
    /// `actions[g]` are the applicable actions of graph `g` of `batch`.
    pub fn new(layout: &ActionLayout, batch: &Batch, actions: &[&[ActionRef]]) -> ActionBatch {
        ActionBatch::at(layout, &batch.node_offsets, actions)
    }

    /// The applicable actions of a batch of one graph.
    pub fn single(layout: &ActionLayout, actions: &[ActionRef]) -> ActionBatch {
        ActionBatch::at(layout, &[0], &[actions])
    }

    /// `actions[g]` are the applicable actions of the graph whose first node is `offsets[g]`.
    fn at(layout: &ActionLayout, offsets: &[u32], actions: &[&[ActionRef]]) -> ActionBatch {
        let total: usize = actions.iter().map(|a| a.len()).sum();
        let mut state = Vec::with_capacity(total);
        let mut x = Vec::with_capacity(total * layout.width);
        let mut args: Vec<(Vec<u32>, Vec<u32>)> = vec![(Vec::new(), Vec::new()); layout.max_arity];
        for (g, list) in actions.iter().enumerate() {
            for a in list.iter() {
                let id = state.len() as u32;
                state.push(g as u32);
                x.extend_from_slice(&layout.features[a.schema]);
                for (k, &o) in a.args.iter().enumerate() {
                    args[k].0.push(id);
                    args[k].1.push(offsets[g] + o);
                }
            }
        }
        ActionBatch {
            actions: total,
            state: state.into(),
            x: DMatrix::from_vec(layout.width, total, x),
            args: args
                .into_iter()
                .map(|(a, n)| (a.into(), n.into()))
                .collect(),
        }
    }
}
