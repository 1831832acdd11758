//! A zero-phase Butterworth low-pass filter for the motion metrics, as SciPy's
//! `sosfiltfilt(butter(order, cutoff, fs=rate, output="sos"), x)` computes it: the digital
//! filter from the analog prototype by the bilinear transform with pre-warping, as cascaded
//! second-order sections; the signal extended at both ends by an odd reflection; each pass
//! started from the sections' steady state for the first sample; forward, then backward.
//!
//! Written here because no maintained, permissively licensed Rust crate offers `sosfiltfilt`
//! with SciPy's padding and initial conditions, which the metrics must match to be comparable.

use std::f64::consts::PI;

/// One second-order section `b0 + b1 z^-1 + b2 z^-2 / (1 + a1 z^-1 + a2 z^-2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b: [f64; 3],
    a: [f64; 2],
}

impl Section {
    /// The state of the transposed direct form II for a constant input of 1 at steady state.
    fn steady_state(&self) -> [f64; 2] {
        let gain = self.b.iter().sum::<f64>() / (1.0 + self.a[0] + self.a[1]);
        let z2 = self.b[2] - self.a[1] * gain;
        [self.b[1] - self.a[0] * gain + z2, z2]
    }

    fn gain_at_dc(&self) -> f64 {
        self.b.iter().sum::<f64>() / (1.0 + self.a[0] + self.a[1])
    }
}

/// A filter design that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterDesignError {
    /// The order is odd or outside 2 to 16.
    #[error("Butterworth order {0}: expected an even order from 2 to 16")]
    Order(usize),
    /// The cutoff is not between 0 and the Nyquist frequency of the sampling rate.
    #[error("cutoff {cutoff} Hz at {rate} Hz sampling: expected 0 < cutoff < {} Hz", rate / 2.0)]
    Cutoff {
        /// The -3 dB frequency asked for (Hz).
        cutoff: f64,
        /// The sampling rate (Hz).
        rate: f64,
    },
}

/// A Butterworth low-pass filter of even order.
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    sections: Vec<Section>,
}

impl Butterworth {
    /// A low-pass of `order` (even, 2 to 16) with its -3 dB point at `cutoff` Hz for signals
    /// sampled at `rate` Hz (`cutoff` below the Nyquist frequency).
    pub fn low_pass(order: usize, cutoff: f64, rate: f64) -> Result<Self, FilterDesignError> {
        if !(2..=16).contains(&order) || !order.is_multiple_of(2) {
            return Err(FilterDesignError::Order(order));
        }
        if !(cutoff > 0.0 && rate.is_finite() && cutoff < rate / 2.0) {
            return Err(FilterDesignError::Cutoff { cutoff, rate });
        }
        // pre-warped analog cutoff for the bilinear transform s = 2 fs (z - 1) / (z + 1)
        let k = (PI * cutoff / rate).tan();
        let sections = (0..order / 2)
            .map(|i| {
                // a conjugate pole pair of the prototype: s^2 + 2 cos(theta) s + 1
                let theta = PI * (2 * i + 1) as f64 / (2 * order) as f64;
                let c = 2.0 * theta.cos();
                let norm = 1.0 + c * k + k * k;
                let b0 = k * k / norm;
                Section { b: [b0, 2.0 * b0, b0], a: [2.0 * (k * k - 1.0) / norm, (1.0 - c * k + k * k) / norm] }
            })
            .collect();
        Ok(Self { sections })
    }

    /// Samples SciPy pads at each end: `3 (2 sections + 1)`.
    fn pad_length(&self) -> usize {
        3 * (2 * self.sections.len() + 1)
    }

    /// One causal pass over `x`, each section started in the steady state of `x[0]`.
    fn pass(&self, x: &mut [f64]) {
        let Some(&first) = x.first() else { return };
        let mut level = first;
        for section in &self.sections {
            let [s1, s2] = section.steady_state();
            let (mut z1, mut z2) = (s1 * level, s2 * level);
            level *= section.gain_at_dc();
            for v in x.iter_mut() {
                let input = *v;
                let y = section.b[0] * input + z1;
                z1 = section.b[1] * input - section.a[0] * y + z2;
                z2 = section.b[2] * input - section.a[1] * y;
                *v = y;
            }
        }
    }

    /// The zero-phase filtered signal (forward and backward passes, so the magnitude response
    /// is squared: the effective order doubles and the cutoff is -6 dB). Signals no longer
    /// than the padding are returned as they are.
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let pad = self.pad_length();
        let n = x.len();
        if n <= pad {
            return x.to_vec();
        }
        // odd extension: 2 x[0] - x[pad..0], and 2 x[n-1] - x[n-2..n-2-pad]
        let mut extended = Vec::with_capacity(n + 2 * pad);
        extended.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
        extended.extend_from_slice(x);
        extended.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
        self.pass(&mut extended);
        extended.reverse();
        self.pass(&mut extended);
        extended.reverse();
        extended[pad..pad + n].to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_match_scipy() {
        // scipy.signal.butter(4, 10, fs=100, output="sos")
        let filter = Butterworth::low_pass(4, 10.0, 100.0).unwrap();
        let expected = [
            [0.004824343357716228, 0.009648686715432456, 0.004824343357716228, -1.0485995763626117, 0.2961403575616696],
            [1.0, 2.0, 1.0, -1.3209134308194264, 0.6327387928852766],
        ];
        // SciPy puts the gain in the first section; compare each section's shape and the
        // total gain
        let total: f64 = filter.sections.iter().map(|s| s.b[0]).product();
        assert!((total - expected[0][0]).abs() < 1e-12, "{total}");
        let mut poles: Vec<[f64; 2]> = filter.sections.iter().map(|s| s.a).collect();
        poles.sort_by(|x, y| y[0].total_cmp(&x[0]));
        for (got, want) in poles.iter().zip(&expected) {
            assert!((got[0] - want[3]).abs() < 1e-12 && (got[1] - want[4]).abs() < 1e-12, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn filtfilt_matches_scipy_on_a_step_and_a_ramp() {
        // scipy.signal.sosfiltfilt(butter(4, 10, fs=100, output="sos"), x) for
        // x = [0]*30 + [1]*30 + [1 + 0.1 k for k in 1..=40]
        let mut x = vec![0.0; 30];
        x.extend(std::iter::repeat_n(1.0, 30));
        x.extend((1..=40).map(|k| 1.0 + 0.1 * k as f64));
        let y = Butterworth::low_pass(4, 10.0, 100.0).unwrap().filtfilt(&x);
        let expected = [
            (0, 3.534473992290544e-05),
            (27, 0.06284453933813486),
            (29, 0.3981346148731241),
            (30, 0.6019490241752876),
            (32, 0.9371524991286276),
            (59, 1.0502289689143491),
            (60, 1.1103076082936385),
            (99, 4.999223924587762),
        ];
        for (i, want) in expected {
            assert!((y[i] - want).abs() < 1e-9, "y[{i}] = {} against {want}", y[i]);
        }
    }

    #[test]
    fn zero_phase_passes_slow_motion_and_removes_fast_oscillation() {
        let rate = 100.0;
        let filter = Butterworth::low_pass(4, 10.0, rate).unwrap();
        let slow: Vec<f64> = (0..400).map(|k| (2.0 * PI * 1.0 * k as f64 / rate).sin()).collect();
        let fast: Vec<f64> = (0..400).map(|k| (2.0 * PI * 30.0 * k as f64 / rate).sin()).collect();
        let slow_out = filter.filtfilt(&slow);
        let fast_out = filter.filtfilt(&fast);
        let inner = 50..350;
        let slow_error = inner.clone().map(|k| (slow_out[k] - slow[k]).abs()).fold(0.0, f64::max);
        let fast_left = inner.map(|k| fast_out[k].abs()).fold(0.0, f64::max);
        assert!(slow_error < 1e-3, "a 1 Hz sine passes unshifted: {slow_error}");
        assert!(fast_left < 1e-3, "a 30 Hz sine is removed: {fast_left}");
    }

    #[test]
    fn bad_designs_are_refused() {
        assert!(Butterworth::low_pass(3, 10.0, 100.0).unwrap_err().to_string().contains("even order"));
        assert!(Butterworth::low_pass(4, 60.0, 100.0).unwrap_err().to_string().contains("cutoff"));
    }
}
