//! The controller's part of a scenario, on its own: what a real machine's controller needs
//! (period, impedance, estimator, supervisor), read from the same JSON sections as a scenario,
//! so that a scenario tuned in simulation configures the machine unchanged.

use serde::Deserialize;

use super::{
    controller_params, from_json_with_paths, ControllerSpec, EstimatorSpec, ImpedanceSpec,
    SupervisorSpec,
};
use crate::controller::supervisor::SupervisedController;
use crate::controller::Controller;
use crate::error::Result;
use crate::model::Model;

/// The `controller`, `impedance`, `estimator` and `supervisor` sections.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The controller section (period, margins, workspace).
    pub controller: ControllerSpec,
    /// The impedance.
    pub impedance: ImpedanceSpec,
    /// The estimator.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The supervisor.
    #[serde(default)]
    pub supervisor: SupervisorSpec,
}

impl ControllerConfig {
    /// Parses JSON text; errors name the dotted path of the field.
    pub fn from_json(text: &str) -> Result<Self> {
        from_json_with_paths(text)
    }

    /// The supervised controller on `model` (the controller's nominal platform); refuses
    /// invalid values, naming the field.
    pub fn supervised(&self, model: &Model) -> Result<SupervisedController> {
        let params = controller_params(
            &self.controller,
            &self.impedance,
            &self.estimator,
            &model.params,
        );
        SupervisedController::new(
            Controller::new(model.clone(), params)?,
            self.supervisor
                .params(&crate::controller::machine_scale::MachineScale::of(
                    &model.params,
                )),
        )
    }
}
