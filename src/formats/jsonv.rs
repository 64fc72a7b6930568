//! Typed access to fields of parsed JSON values, with errors that name the
//! field path (`annotations[3].hand_palm[1]`).

use serde_json::Value;

/// What kind of JSON value `v` is, for error messages.
pub fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A finite number.
pub fn number(v: &Value, field: &str) -> Result<f64, String> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(format!("field `{field}`: non-finite number {x}")),
        None => Err(format!("field `{field}`: expected a number, found {}", kind(v))),
    }
}

/// A number that may be NaN/Inf (point coordinates: the caller reports
/// non-finite values with their point index).
pub fn any_number(v: &Value, field: &str) -> Result<f64, String> {
    v.as_f64().ok_or_else(|| format!("field `{field}`: expected a number, found {}", kind(v)))
}

/// An array of exactly `N` numbers. A single nested array (`[[x, y, z]]`,
/// numpy's `tolist()` of a 1×N array) is accepted too.
pub fn array<const N: usize>(v: &Value, field: &str, finite: bool) -> Result<[f64; N], String> {
    let a = v.as_array().ok_or_else(|| format!("field `{field}`: expected {N} numbers, found {}", kind(v)))?;
    let a = match a.as_slice() {
        [inner @ Value::Array(_)] if N != 1 => inner.as_array().expect("matched an array"),
        _ => a,
    };
    if a.len() != N {
        return Err(format!("field `{field}`: expected {N} numbers, found {}", a.len()));
    }
    let mut out = [0.0; N];
    for (i, x) in a.iter().enumerate() {
        out[i] = if finite { number(x, field)? } else { any_number(x, field)? };
    }
    Ok(out)
}

/// An R×C matrix given as a list of rows.
pub fn matrix<const R: usize, const C: usize>(v: &Value, field: &str) -> Result<[[f64; C]; R], String> {
    let rows = v.as_array().ok_or_else(|| format!("field `{field}`: expected a {R}×{C} array, found {}", kind(v)))?;
    if rows.len() != R {
        return Err(format!("field `{field}`: expected {R} rows, found {}", rows.len()));
    }
    let mut m = [[0.0; C]; R];
    for (i, r) in rows.iter().enumerate() {
        m[i] = array::<C>(r, &format!("{field}[{i}]"), true)?;
    }
    Ok(m)
}

/// A list of 3-vectors (N×3).
pub fn points(v: &Value, field: &str, finite: bool) -> Result<Vec<[f64; 3]>, String> {
    let rows = v.as_array().ok_or_else(|| format!("field `{field}`: expected an N×3 array, found {}", kind(v)))?;
    rows.iter().enumerate().map(|(i, r)| array::<3>(r, &format!("{field}[{i}]"), finite)).collect()
}
