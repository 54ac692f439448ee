//! Reading a platform file (TOML) into a validated [`Model`].

use crate::error::{Error, Result};
use crate::model::Model;
use crate::params::ModelParams;

/// Parses the text of a platform file into parameters, without validating their values.
///
/// Syntax errors, missing and unknown fields and wrong types are refused with
/// [`Error::File`], whose `path` is the dotted path of the field (`legs.rod.mass`).
pub fn parse_params(text: &str) -> Result<ModelParams> {
    from_toml_with_paths(text)
}

/// Parses TOML text into `T`; errors name the dotted path of the field (platform files, and
/// scenario files read in Rust).
pub(crate) fn from_toml_with_paths<T: serde::de::DeserializeOwned>(text: &str) -> Result<T> {
    let de = toml::Deserializer::parse(text).map_err(|e| Error::File {
        path: String::new(),
        message: e.to_string().trim().to_string(),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        Error::File {
            path: if path == "." { String::new() } else { path },
            message: e.into_inner().message().trim().to_string(),
        }
    })
}

/// Parses and validates a platform file's text (see [`Model::new`] for the rules).
pub fn model_from_toml(text: &str) -> Result<Model> {
    Model::new(parse_params(text)?)
}

/// The text of a platform file for these parameters (the inverse of [`parse_params`]).
pub fn params_to_toml(params: &ModelParams) -> Result<String> {
    toml::to_string(params).map_err(|e| Error::File {
        path: String::new(),
        message: e.to_string(),
    })
}
