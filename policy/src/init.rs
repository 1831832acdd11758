//! Seeded weight initialisation. candle draws random initial weights on the CPU from the
//! thread's unseeded generator, so a run could not be repeated; this variable store draws each
//! variable from a generator seeded by the run's seed and the variable's name (independent of
//! creation order), with candle's initialisation rules, and keeps the variables in a `VarMap`.

use candle_core::{DType, Device, Result, Shape, Tensor, Var};
use candle_nn::init::NormalOrUniform;
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};

/// A `VarMap` whose new variables are drawn from seeded generators.
#[derive(Clone)]
pub struct SeededVarMap {
    varmap: VarMap,
    seed: u64,
}

/// FNV-1a hash of a variable name.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

impl SeededVarMap {
    /// A store over `varmap` seeded with `seed`.
    pub fn new(varmap: VarMap, seed: u64) -> Self {
        Self { varmap, seed }
    }

    /// A `VarBuilder` that creates its variables in this store.
    pub fn builder(&self, device: &Device) -> VarBuilder<'static> {
        VarBuilder::from_backend(Box::new(self.clone()), DType::F32, device.clone())
    }

    fn draw(&self, shape: &Shape, name: &str, init: Init, device: &Device) -> Result<Tensor> {
        let n = shape.elem_count();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ name_hash(name));
        let values: Vec<f32> = match init {
            Init::Const(v) => vec![v as f32; n],
            Init::Randn { mean, stdev } => {
                let d = Normal::new(mean, stdev.max(1e-12)).map_err(candle_core::Error::wrap)?;
                (0..n).map(|_| d.sample(&mut rng) as f32).collect()
            }
            Init::Uniform { lo, up } => {
                let d = Uniform::new(lo, up.max(lo + 1e-12)).map_err(candle_core::Error::wrap)?;
                (0..n).map(|_| d.sample(&mut rng) as f32).collect()
            }
            Init::Kaiming { dist, fan, non_linearity } => {
                let std = non_linearity.gain() / (fan.for_shape(shape) as f64).sqrt();
                match dist {
                    NormalOrUniform::Normal => {
                        let d = Normal::new(0.0, std).map_err(candle_core::Error::wrap)?;
                        (0..n).map(|_| d.sample(&mut rng) as f32).collect()
                    }
                    NormalOrUniform::Uniform => {
                        let bound = 3f64.sqrt() * std;
                        let d = Uniform::new(-bound, bound).map_err(candle_core::Error::wrap)?;
                        (0..n).map(|_| d.sample(&mut rng) as f32).collect()
                    }
                }
            }
        };
        Tensor::from_vec(values, shape.clone(), device)
    }
}

impl SimpleBackend for SeededVarMap {
    fn get(&self, s: Shape, name: &str, h: Init, dtype: DType, dev: &Device) -> Result<Tensor> {
        let mut data = self.varmap.data().lock().expect("var map lock");
        if let Some(var) = data.get(name) {
            if var.shape() != &s {
                candle_core::bail!("variable '{name}' has shape {:?}, asked for {:?}", var.shape(), s);
            }
            return Ok(var.as_tensor().clone());
        }
        let var = Var::from_tensor(&self.draw(&s, name, h, dev)?.to_dtype(dtype)?)?;
        let tensor = var.as_tensor().clone();
        data.insert(name.to_owned(), var);
        Ok(tensor)
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> Result<Tensor> {
        match self.varmap.data().lock().expect("var map lock").get(name) {
            Some(var) => Ok(var.as_tensor().clone()),
            None => candle_core::bail!("no variable named '{name}'"),
        }
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.varmap.data().lock().expect("var map lock").contains_key(name)
    }
}
