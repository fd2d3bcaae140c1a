//! Neural-network core: reverse-mode autodiff over whole nalgebra matrices.
