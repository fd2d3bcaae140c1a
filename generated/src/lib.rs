//! Domains compiled from `domains/*.pddl`. The domain compiler fills this crate; until then it holds none.
