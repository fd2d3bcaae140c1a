//! GASP runtime.
