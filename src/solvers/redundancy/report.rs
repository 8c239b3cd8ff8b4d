//! The pieces of the report of the `schemes` form: matrices and vectors with rounding
//! dust printed as zero, and one scheme's outcome (its command, items, notes, tables).

use super::context::{command_unit, Ctx};
use crate::report::{Item, Table, Value};
use nalgebra::{DMatrix, DVector};

/// A matrix value, rounding dust printed as zero.
pub fn mat(m: &DMatrix<f64>) -> Value {
    Value::Matrix(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| clean(m[(i, j)])).collect())
            .collect(),
    )
}

/// A vector value, rounding dust printed as zero.
pub fn vecv(v: &DVector<f64>) -> Value {
    Value::Vector(v.iter().map(|x| clean(*x)).collect())
}

/// Rounding dust (|x| < 1e−13) printed as zero.
pub fn clean(x: f64) -> f64 {
    if x.abs() < 1e-13 {
        0.0
    } else {
        x
    }
}

/// An item of a scheme: key, label, value and unit.
pub type OutItem = (String, String, Value, Option<String>);

/// One scheme's outcome.
pub struct Outcome {
    pub x: DVector<f64>,
    pub items: Vec<OutItem>,
    pub notes: Vec<String>,
    pub tables: Vec<Table>,
}

impl Outcome {
    pub fn new(x: DVector<f64>) -> Self {
        Outcome {
            x,
            items: Vec::new(),
            notes: Vec::new(),
            tables: Vec::new(),
        }
    }
    pub fn item(&mut self, key: &str, label: &str, v: Value) {
        self.items.push((key.into(), label.into(), v, None));
    }
    /// An item over the joints `joints`, in the command's unit.
    pub fn joint_item(
        &mut self,
        ctx: &Ctx,
        joints: impl IntoIterator<Item = usize>,
        key: &str,
        label: &str,
        v: Value,
    ) {
        let unit = command_unit(ctx, joints);
        self.items.push((key.into(), label.into(), v, unit));
    }
}

/// Sets an item's unit, when there is one.
pub fn with_unit(item: &mut Item, unit: Option<String>) {
    item.unit = unit;
}
