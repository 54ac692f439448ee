//! Reading a platform file (TOML) into a validated [`Model`].

use crate::error::{Error, Result};
use crate::model::Model;
use crate::params::ModelParams;

/// Parses the text of a platform file into parameters, without validating their values.
///
/// Syntax errors, missing and unknown fields and wrong types are refused with
/// [`Error::File`], whose `path` is the dotted path of the field (`legs.rod.mass`).
pub fn parse_params(text: &str) -> Result<ModelParams> {
    let params: ModelParams = from_toml_with_paths(text)?;
    // The TOML reader fills a fixed-size array from the first values and drops the rest: an
    // array longer than its field would be read truncated, silently. Compare every array of
    // the file with the parameters as read.
    let raw: toml::Value = toml::from_str(text).map_err(|e| Error::File {
        path: String::new(),
        message: e.to_string().trim().to_string(),
    })?;
    let read = toml::Value::try_from(&params).map_err(|e| Error::File {
        path: String::new(),
        message: e.to_string(),
    })?;
    same_lengths(&raw, &read, "")?;
    Ok(params)
}

/// Refuses an array of `raw` (the file) longer or shorter than the same field of `read` (the
/// parameters as read), naming its dotted path.
fn same_lengths(raw: &toml::Value, read: &toml::Value, path: &str) -> Result<()> {
    match (raw, read) {
        (toml::Value::Table(r), toml::Value::Table(p)) => {
            for (key, value) in r {
                if let Some(other) = p.get(key) {
                    let sub = if path.is_empty() {
                        key.clone()
                    } else {
                        format!("{path}.{key}")
                    };
                    same_lengths(value, other, &sub)?;
                }
            }
            Ok(())
        }
        (toml::Value::Array(r), toml::Value::Array(p)) => {
            if r.len() != p.len() {
                return Err(Error::File {
                    path: path.to_string(),
                    message: format!("{} values given, the field takes {}", r.len(), p.len()),
                });
            }
            for (k, (a, b)) in r.iter().zip(p).enumerate() {
                same_lengths(a, b, &format!("{path}[{k}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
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
