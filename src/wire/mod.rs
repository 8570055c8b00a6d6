//! 3D wireframes: meshes with vertex, edge and face tables, primitives, transforms, every projection
//! of the course material, near-plane clipping and exact hidden-line removal.

pub mod hidden;
pub mod io;
mod mesh;
pub mod patch;
pub mod primitives;
pub mod projection;
pub mod shade;
pub mod transform;

pub use hidden::{hidden_lines, hidden_lines_creased, hidden_lines_with, Curve3, Hidden, Lines, Occluders};
pub use mesh::{Edge, Mesh, MeshReport};
pub use projection::Projection;
