//! JSON has no NaN or infinity: serde_json writes them as `null`. Fields
//! that can legitimately hold one (the t of an exactly fitted model, the
//! VIF of a constant column) read `null` back as NaN.

use serde::{Deserialize, Deserializer};

pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
