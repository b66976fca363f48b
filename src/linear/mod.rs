//! Linear analysis of any model: linearisation about the static equilibrium
//! (`linearise`), natural modes with their Lin & Parker types and strain energy per
//! element (`modes`, `classify`, `energy`), and Floquet stability of the periodic
//! system over one mesh-stiffness period (`period`, `floquet`); mode-shape figures
//! (`shapes`); the statics `gearc check`
//! reports (`statics`: mesh forces, floating and divergent modes). See docs/modes.md.

pub mod campbell;
pub mod classify;
pub mod energy;
pub mod floquet;
pub mod linearise;
pub mod modes;
pub mod period;
pub mod prepare;
pub mod shapes;
pub mod statics;

pub use classify::ModeType;
pub use linearise::{linearise, LinearSystem};
pub use modes::{modal_analysis, ModalAnalysis, Mode};
pub use prepare::{prepare, LinearModel};
