//! DDPM noise schedule (squaredcos_cap_v2, as Diffusion Policy trains with) and the DDPM and
//! DDIM sampling steps, written out because candle's schedulers are inference-only and tied to
//! image models. All coefficients are f64; the step functions work on flat f32 slices so that
//! they serve tensors of any shape.

use crate::error::{PolicyError, Result};

/// Largest beta of the cosine schedule (as in `diffusers`).
const MAX_BETA: f64 = 0.999;

/// The noise schedule of `steps` diffusion steps.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    /// beta_t.
    pub betas: Vec<f64>,
    /// alpha_bar_t = prod_{s <= t} (1 - beta_s).
    pub alphas_cumprod: Vec<f64>,
}

impl NoiseSchedule {
    /// The squaredcos_cap_v2 schedule: alpha_bar(t) = cos^2(((t / T) + 0.008) / 1.008 * pi / 2),
    /// beta_t = min(1 - alpha_bar(t + 1) / alpha_bar(t), 0.999).
    pub fn squaredcos_cap_v2(steps: usize) -> Result<Self> {
        if steps == 0 {
            return Err(PolicyError::Config { field: "diffusion_steps", reason: "must be at least 1".into() });
        }
        let alpha_bar = |t: f64| ((t + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
        let betas: Vec<f64> = (0..steps)
            .map(|i| {
                let (t1, t2) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
                (1.0 - alpha_bar(t2) / alpha_bar(t1)).min(MAX_BETA)
            })
            .collect();
        let mut product = 1.0;
        let alphas_cumprod = betas
            .iter()
            .map(|b| {
                product *= 1.0 - b;
                product
            })
            .collect();
        Ok(Self { betas, alphas_cumprod })
    }

    /// Number of diffusion steps.
    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    /// The coefficients of `add_noise` at step `t`: (sqrt(alpha_bar), sqrt(1 - alpha_bar)).
    pub fn noise_coefficients(&self, t: usize) -> (f64, f64) {
        let ab = self.alphas_cumprod[t];
        (ab.sqrt(), (1.0 - ab).sqrt())
    }

    /// x_t = sqrt(alpha_bar_t) x_0 + sqrt(1 - alpha_bar_t) noise.
    pub fn add_noise(&self, x0: &[f32], noise: &[f32], t: usize) -> Vec<f32> {
        let (a, b) = self.noise_coefficients(t);
        x0.iter().zip(noise).map(|(&x, &n)| (a * x as f64 + b * n as f64) as f32).collect()
    }

    /// The clean sample that a noise prediction implies, clipped to [-1, 1] as the
    /// normalised actions are: x_0 = (x_t - sqrt(1 - alpha_bar) eps) / sqrt(alpha_bar).
    fn predicted_x0(&self, xt: &[f32], eps: &[f32], t: usize, clip: bool) -> Vec<f64> {
        let (a, b) = self.noise_coefficients(t);
        xt.iter()
            .zip(eps)
            .map(|(&x, &e)| {
                let x0 = (x as f64 - b * e as f64) / a;
                if clip { x0.clamp(-1.0, 1.0) } else { x0 }
            })
            .collect()
    }

    /// The DDIM timesteps of a `count`-step sampler, from the noisiest down to 0.
    pub fn ddim_timesteps(&self, count: usize) -> Result<Vec<usize>> {
        if count == 0 || count > self.steps() {
            return Err(PolicyError::Config {
                field: "inference_steps",
                reason: format!("{count} is outside 1..={}", self.steps()),
            });
        }
        let stride = self.steps() / count;
        Ok((0..count).rev().map(|i| i * stride).collect())
    }

    /// One deterministic DDIM step (eta = 0, Song et al. 2021, eq. 12) from x_t to x_prev,
    /// `prev` None meaning the final step to x_0.
    pub fn ddim_step(&self, xt: &[f32], eps: &[f32], t: usize, prev: Option<usize>, clip: bool) -> Vec<f32> {
        let x0 = self.predicted_x0(xt, eps, t, clip);
        let (a, b) = self.noise_coefficients(t);
        let ab_prev = prev.map_or(1.0, |p| self.alphas_cumprod[p]);
        xt.iter()
            .zip(&x0)
            .map(|(&x, &x0)| {
                // the noise that x_t and the (clipped) x_0 imply
                let eps = (x as f64 - a * x0) / b;
                (ab_prev.sqrt() * x0 + (1.0 - ab_prev).sqrt() * eps) as f32
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cosine_schedule_matches_its_closed_form() {
        let s = NoiseSchedule::squaredcos_cap_v2(100).unwrap();
        let f = |t: f64| ((t / 100.0 + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
        for t in [0usize, 10, 50, 98] {
            // alpha_bar telescopes: prod (alpha_bar(t+1) / alpha_bar(t)) = alpha_bar(t+1) / alpha_bar(0)
            assert!((s.alphas_cumprod[t] - f(t as f64 + 1.0) / f(0.0)).abs() < 1e-9, "t = {t}");
        }
        assert!(s.betas.iter().all(|&b| b > 0.0 && b <= MAX_BETA));
        assert!(s.betas.windows(2).all(|w| w[1] >= w[0]), "betas grow");
        assert!(NoiseSchedule::squaredcos_cap_v2(0).is_err());
    }

    #[test]
    fn add_noise_follows_its_formula_and_the_true_noise_recovers_x0() {
        let s = NoiseSchedule::squaredcos_cap_v2(100).unwrap();
        let (x0, noise) = ([0.5f32, -0.25], [1.0f32, -2.0]);
        let t = 40;
        let ab = s.alphas_cumprod[t];
        let xt = s.add_noise(&x0, &noise, t);
        for k in 0..2 {
            let expected = ab.sqrt() * x0[k] as f64 + (1.0 - ab).sqrt() * noise[k] as f64;
            assert!((xt[k] as f64 - expected).abs() < 1e-6);
        }
        // with the true noise, the predicted x0 is x0
        let predicted = s.predicted_x0(&xt, &noise, t, false);
        for k in 0..2 {
            assert!((predicted[k] - x0[k] as f64).abs() < 1e-6);
        }
    }

    #[test]
    fn a_ddim_step_at_eta_zero_keeps_the_implied_noise() {
        let s = NoiseSchedule::squaredcos_cap_v2(100).unwrap();
        let (x0, noise) = ([0.3f32, -0.7, 0.1], [0.5f32, 1.5, -1.0]);
        let steps = s.ddim_timesteps(10).unwrap();
        assert_eq!(steps, [90, 80, 70, 60, 50, 40, 30, 20, 10, 0]);
        let xt = s.add_noise(&x0, &noise, 90);
        let prev = s.ddim_step(&xt, &noise, 90, Some(80), false);
        // x_prev = sqrt(ab_prev) x0 + sqrt(1 - ab_prev) eps: the same x0 and noise one level down
        let expected = s.add_noise(&x0, &noise, 80);
        for k in 0..3 {
            assert!((prev[k] - expected[k]).abs() < 1e-5);
        }
        // the final step returns x0
        let last = s.ddim_step(&s.add_noise(&x0, &noise, 0), &noise, 0, None, false);
        for k in 0..3 {
            assert!((last[k] - x0[k]).abs() < 1e-5);
        }
        assert!(s.ddim_timesteps(0).is_err() && s.ddim_timesteps(101).is_err());
    }
}
