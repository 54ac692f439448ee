//! Batched array arguments: `(..., *item)` float arrays, with the leading shape shared by all
//! arguments of a call or absent (broadcast).

use crate::errors::input;
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// `obj` as a float64 array (numpy's `asarray`), or an `InputError` naming the argument.
pub(crate) fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| input(format!("`{name}` must be an array of numbers: {e}")))?;
    arr.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| input(format!("`{name}` must be an array of numbers")))
}

/// One argument, copied into a contiguous buffer.
pub(crate) struct Arg {
    name: &'static str,
    values: Vec<f64>,
    item: usize,
    lead: Vec<usize>,
}

impl Arg {
    /// Reads `obj` as a float array whose trailing dimensions are `item_shape`.
    pub(crate) fn new(
        obj: &Bound<'_, PyAny>,
        name: &'static str,
        item_shape: &[usize],
    ) -> PyResult<Self> {
        let arr = float_array(obj, name)?;
        let shape = arr.shape().to_vec();
        let k = item_shape.len();
        if shape.len() < k || shape[shape.len() - k..] != *item_shape {
            return Err(input(format!(
                "`{name}` must have shape (..., {}), got {:?}",
                item_shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                shape
            )));
        }
        let ro = arr.readonly();
        let values: Vec<f64> = ro.as_array().iter().copied().collect();
        if let Some(pos) = values.iter().position(|v| !v.is_finite()) {
            return Err(input(format!(
                "`{name}` must be finite; element {pos} (flat index) is {}",
                values[pos]
            )));
        }
        Ok(Self {
            name,
            values,
            item: item_shape.iter().product(),
            lead: shape[..shape.len() - k].to_vec(),
        })
    }

    /// Item `row` of the batch (the only item when the argument has no leading shape).
    pub(crate) fn row(&self, row: usize) -> &[f64] {
        if self.lead.is_empty() {
            &self.values[..self.item]
        } else {
            &self.values[row * self.item..(row + 1) * self.item]
        }
    }

    /// The values, checked to lie in `[lo, hi]`.
    pub(crate) fn check_range(&self, lo: f64, hi: f64, rule: &str) -> PyResult<()> {
        if let Some(pos) = self.values.iter().position(|&v| !(v >= lo && v <= hi)) {
            return Err(input(format!(
                "`{}` {rule}; element {pos} (flat index) is {}",
                self.name, self.values[pos]
            )));
        }
        Ok(())
    }

    /// The values as a flat slice.
    pub(crate) fn flat(&self) -> &[f64] {
        &self.values
    }

    /// The leading shape.
    pub(crate) fn lead(&self) -> &[usize] {
        &self.lead
    }
}

/// The common leading shape of a call's arguments; each has it or none.
pub(crate) fn common_lead(args: &[&Arg]) -> PyResult<Vec<usize>> {
    let mut lead: Vec<usize> = Vec::new();
    let mut from = "";
    for a in args {
        if a.lead.is_empty() {
            continue;
        }
        if lead.is_empty() {
            lead = a.lead.clone();
            from = a.name;
        } else if a.lead != lead {
            return Err(input(format!(
                "`{}` has leading shape {:?} but `{from}` has {:?}; give them the same, or none",
                a.name, a.lead, lead
            )));
        }
    }
    Ok(lead)
}

/// Number of rows of a leading shape (1 for none).
pub(crate) fn rows(lead: &[usize]) -> usize {
    lead.iter().product()
}

/// A float array of shape `lead + item` from a flat buffer.
pub(crate) fn output<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    lead: &[usize],
    item: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape: Vec<usize> = lead.iter().chain(item.iter()).copied().collect();
    let arr = numpy::PyArray1::from_vec(py, values);
    arr.reshape(shape)
}
