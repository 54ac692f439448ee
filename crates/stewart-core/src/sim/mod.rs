//! The simulated machine and closed-loop scenarios (feature `sim`, needs std).

pub mod drive;
pub mod plant;
pub mod run;
pub mod scenario;

pub use drive::DriveParams;
pub use plant::{Measurement, Plant};
pub use run::{log_columns, Simulation};
pub use scenario::Scenario;
