//! The simulated machine and closed-loop scenarios (feature `sim`, needs std).

pub mod batch;
pub mod drive;
pub mod mechanism;
pub mod plant;
pub mod run;
pub mod scenario;

pub use batch::Batch;
pub use drive::DriveParams;
pub use plant::{Measurement, Plant};
pub use run::{log_columns, Simulation};
pub use scenario::Scenario;
