//! Test inputs shared by the graph and model tests: the drone domains and a small grid.

pub const SIMPLE: &str = include_str!("../../../domains/droneworld_simple.pddl");
pub const SIMPLE_SIDECAR: &str = include_str!("../../../domains/droneworld_simple.toml");
pub const SCAN: &str = include_str!("../../../domains/droneworld_scan.pddl");
pub const SCAN_SIDECAR: &str = include_str!("../../../domains/droneworld_scan.toml");

/// A 3x2 grid whose cell p_2_1 is an obstacle (in no adjacency fact); the drone starts at
/// p_0_0 and must reach p_2_0.
pub const SIMPLE_3X2: &str = "(define (problem g) (:domain droneworld_simple_dir)
  (:objects drone - unit p_0_0 p_1_0 p_2_0 p_0_1 p_1_1 p_2_1 - position)
  (:init (at drone p_0_0)
    (north-of p_0_1 p_0_0) (south-of p_0_0 p_0_1) (north-of p_1_1 p_1_0) (south-of p_1_0 p_1_1)
    (east-of p_1_0 p_0_0) (west-of p_0_0 p_1_0) (east-of p_2_0 p_1_0) (west-of p_1_0 p_2_0)
    (east-of p_1_1 p_0_1) (west-of p_0_1 p_1_1))
  (:goal (at drone p_2_0)))";
