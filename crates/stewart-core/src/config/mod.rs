//! The controller's configuration (feature `config`, needs std and `toml`): what a real
//! machine's controller is configured with, read from the same JSON sections as a scenario
//! (`controller`, `impedance`, `estimator`, `supervisor`), so that a scenario tuned in
//! simulation configures the machine unchanged. The simulation's scenario (`sim::Scenario`)
//! uses these sections; it does not own them.

mod controller;
mod sections;

pub use controller::ControllerConfig;
pub use sections::{
    controller_params, AccelerationSpec, AdaptationSpec, ControllerSpec, EstimatorSpec, FrameSpec,
    ImpedanceSpec, MethodSpec, SupervisorSpec,
};

use crate::error::{Error, Result};

/// Parses JSON text into `T`; errors name the dotted path of the field.
pub(crate) fn from_json_with_paths<T: serde::de::DeserializeOwned>(text: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        // The position is in the JSON text the caller made, not in anything the user wrote.
        let message = inner.to_string();
        let at = format!(" at line {} column {}", inner.line(), inner.column());
        Error::File {
            path: if path == "." { String::new() } else { path },
            message: message.strip_suffix(&at).unwrap_or(&message).to_string(),
        }
    })
}
