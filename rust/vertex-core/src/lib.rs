//! Pure Rust core of `activevertex`: an active vertex model of epithelial tissue.
//!
//! Energy `U = Σ_c λ (A_c − A0)² + β P_c² + γ P_c`, overdamped vertex dynamics
//! `η dr_v/dt = −∇_v U + ξ_v + f_ext` with motility noise `⟨ξ ξ⟩ = 2 M η δ(t − t')`,
//! T1 and T2 transitions at free and (sheared) periodic boundaries.
//!
//! Layers, with dependencies flowing one way: [`geometry`] (vectors and boxes) →
//! [`mesh`] (connectivity, stable ids, invariants) → [`topology`] (T1/T2) and
//! [`model`] (energy, forces, stress) → [`motility`], [`rng`] → [`sim`] (the step loop).
//!
//! ```
//! use vertex_core::{mesh::Mesh, model::Model, motility::Field, sim::{Simulation, SimConfig}};
//! let mesh = Mesh::hexagonal(6, 6, false).unwrap();
//! let model = Model::new(1.0, 1.0, 0.1, -0.75).unwrap();
//! let mut sim = Simulation::new(mesh, model, SimConfig { motility: Field::Uniform(0.01), ..SimConfig::default() }).unwrap();
//! sim.run_steps(100).unwrap();
//! assert!(sim.mesh().validate().is_ok());
//! ```

pub mod error;
pub mod geometry;
pub mod mesh;
pub mod model;
pub mod motility;
pub mod rng;
pub mod sim;
pub mod topology;

pub use error::{Divergence, Error, ImplicitFailure, Result};
