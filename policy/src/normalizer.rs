//! Min-max normalisation of low-dimensional data to [-1, 1], fitted on a dataset and saved with
//! each checkpoint (Diffusion Policy's convention for states and actions).

use std::path::Path;

use crate::error::{PolicyError, Result};

/// Ranges below this are treated as constant dimensions, mapped to 0 and restored exactly.
const MIN_RANGE: f64 = 1e-9;

/// Per-dimension minimum and maximum; `normalize` maps [min, max] onto [-1, 1].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MinMaxNormalizer {
    /// Per-dimension minimum of the fitted data.
    pub min: Vec<f64>,
    /// Per-dimension maximum of the fitted data.
    pub max: Vec<f64>,
}

fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PolicyError::NonFinite { what: what.to_owned(), index, value: values[index] }),
        None => Ok(()),
    }
}

impl MinMaxNormalizer {
    /// Fits the ranges of `rows`, each of the same length.
    pub fn fit<'a>(rows: impl IntoIterator<Item = &'a [f64]>) -> Result<Self> {
        let mut rows = rows.into_iter().enumerate();
        let (_, first) =
            rows.next().ok_or_else(|| PolicyError::Shape { what: "normalizer data".into(), expected: 1, got: 0 })?;
        check_finite("normalizer data row 0", first)?;
        let (mut min, mut max) = (first.to_vec(), first.to_vec());
        for (i, row) in rows {
            if row.len() != min.len() {
                return Err(PolicyError::Shape {
                    what: format!("normalizer data row {i}"),
                    expected: min.len(),
                    got: row.len(),
                });
            }
            check_finite(&format!("normalizer data row {i}"), row)?;
            for (d, &v) in row.iter().enumerate() {
                min[d] = min[d].min(v);
                max[d] = max[d].max(v);
            }
        }
        Ok(Self { min, max })
    }

    /// The same normaliser with `dims` mapped from the fixed range [lo, hi] instead of their
    /// fitted one (for values bounded by construction, such as rotation-matrix entries, whose
    /// fitted range can be tiny: min-max would blow their noise up to the full [-1, 1]).
    pub fn with_fixed_range(mut self, dims: std::ops::Range<usize>, lo: f64, hi: f64) -> Self {
        for d in dims {
            self.min[d] = lo;
            self.max[d] = hi;
        }
        self
    }

    /// Checks a loaded normaliser: as many minima as maxima, all finite, none above its
    /// maximum. A dimension with min = max is valid: it is constant in the data, normalised to
    /// 0 and restored to that constant.
    pub fn validate(&self) -> Result<()> {
        if self.min.len() != self.max.len() {
            return Err(PolicyError::Shape {
                what: "normalizer max".into(),
                expected: self.min.len(),
                got: self.max.len(),
            });
        }
        check_finite("normalizer min", &self.min)?;
        check_finite("normalizer max", &self.max)?;
        if let Some(d) = (0..self.dim()).find(|&d| self.min[d] > self.max[d]) {
            return Err(PolicyError::Config {
                field: "min",
                reason: format!("dimension {d}: min {} is above max {}", self.min[d], self.max[d]),
            });
        }
        Ok(())
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.min.len()
    }

    fn check_len(&self, what: &str, values: &[f64]) -> Result<()> {
        if values.len() == self.dim() {
            Ok(())
        } else {
            Err(PolicyError::Shape { what: what.to_owned(), expected: self.dim(), got: values.len() })
        }
    }

    /// Maps `values` from the data range to [-1, 1] (constant dimensions to 0).
    pub fn normalize(&self, values: &[f64]) -> Result<Vec<f64>> {
        self.check_len("normalize input", values)?;
        Ok(values
            .iter()
            .enumerate()
            .map(|(d, &v)| {
                let range = self.max[d] - self.min[d];
                if range < MIN_RANGE { 0.0 } else { 2.0 * (v - self.min[d]) / range - 1.0 }
            })
            .collect())
    }

    /// Maps values in [-1, 1] back to the data range (constant dimensions to their value).
    pub fn denormalize(&self, values: &[f64]) -> Result<Vec<f64>> {
        self.check_len("denormalize input", values)?;
        Ok(values
            .iter()
            .enumerate()
            .map(|(d, &v)| {
                let range = self.max[d] - self.min[d];
                if range < MIN_RANGE { self.min[d] } else { self.min[d] + 0.5 * (v + 1.0) * range }
            })
            .collect())
    }

    /// Reads a normalizer saved with [`MinMaxNormalizer::save`], validating it.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(PolicyError::io(path, "read"))?;
        let normalizer: Self = serde_json::from_str(&text)
            .map_err(|e| PolicyError::File { path: path.to_owned(), reason: e.to_string() })?;
        let invalid = |field, reason: String| PolicyError::InvalidField { path: path.to_owned(), field, reason };
        if normalizer.min.len() != normalizer.max.len() {
            return Err(invalid(
                "max",
                format!("has {} values, min has {}", normalizer.max.len(), normalizer.min.len()),
            ));
        }
        if let Some(d) = (0..normalizer.dim()).find(|&d| {
            normalizer.min[d].is_nan() || normalizer.max[d].is_nan() || normalizer.min[d] > normalizer.max[d]
        }) {
            return Err(invalid(
                "min",
                format!("[{d}] = {} exceeds max[{d}] = {}", normalizer.min[d], normalizer.max[d]),
            ));
        }
        Ok(normalizer)
    }

    /// Writes the normalizer as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("plain numbers serialize");
        crate::atomic::write_atomic(path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loaded_normaliser_is_checked_and_constant_dimensions_are_explicit() {
        let upside_down = MinMaxNormalizer { min: vec![0.0, 2.0], max: vec![1.0, 1.0] };
        let error = upside_down.validate().unwrap_err().to_string();
        assert!(error.contains("dimension 1") && error.contains("above max"), "{error}");
        let broken = MinMaxNormalizer { min: vec![f64::NAN], max: vec![1.0] };
        assert!(broken.validate().unwrap_err().to_string().contains("normalizer min"));
        // min = max is a constant dimension: normalised to 0 and restored exactly
        let constant = MinMaxNormalizer { min: vec![5.0], max: vec![5.0] };
        constant.validate().unwrap();
        assert_eq!(constant.normalize(&[5.0]).unwrap(), [0.0]);
        assert_eq!(constant.denormalize(&[0.7]).unwrap(), [5.0]);
    }

    fn data() -> Vec<Vec<f64>> {
        vec![vec![0.0, -2.0, 5.0], vec![1.0, 2.0, 5.0], vec![0.5, 0.0, 5.0]]
    }

    #[test]
    fn maps_the_data_range_onto_minus_one_to_one() {
        let rows = data();
        let n = MinMaxNormalizer::fit(rows.iter().map(Vec::as_slice)).unwrap();
        assert_eq!(n.normalize(&[0.0, -2.0, 5.0]).unwrap(), vec![-1.0, -1.0, 0.0]);
        assert_eq!(n.normalize(&[1.0, 2.0, 5.0]).unwrap(), vec![1.0, 1.0, 0.0]);
        assert_eq!(n.normalize(&[0.5, 0.0, 5.0]).unwrap(), vec![0.0, 0.0, 0.0]);
    }

    #[test]
    fn round_trips_values_and_files() {
        let rows = data();
        let n = MinMaxNormalizer::fit(rows.iter().map(Vec::as_slice)).unwrap();
        let x = [0.25, 1.5, 5.0];
        let back = n.denormalize(&n.normalize(&x).unwrap()).unwrap();
        for (a, b) in x.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("normalizer.json");
        n.save(&path).unwrap();
        assert_eq!(MinMaxNormalizer::load(&path).unwrap(), n);
    }

    #[test]
    fn rejects_bad_input_naming_it() {
        let rows = [vec![0.0, 1.0], vec![0.0]];
        let error = MinMaxNormalizer::fit(rows.iter().map(Vec::as_slice)).unwrap_err().to_string();
        assert!(error.contains("row 1") && error.contains("expected 2"), "{error}");
        let rows = [vec![0.0, f64::NAN]];
        assert!(MinMaxNormalizer::fit(rows.iter().map(Vec::as_slice)).unwrap_err().to_string().contains("NaN"));
        let n = MinMaxNormalizer { min: vec![0.0], max: vec![1.0] };
        assert!(n.normalize(&[0.0, 1.0]).is_err());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.json");
        std::fs::write(&path, r#"{"min": [2.0], "max": [1.0]}"#).unwrap();
        let error = MinMaxNormalizer::load(&path).unwrap_err().to_string();
        assert!(error.contains("bad.json") && error.contains("'min'"), "{error}");
    }
}
