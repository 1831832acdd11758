//! The observation encoder of every policy network: per-view image encoders and a
//! proprioception MLP give one token per view and one for the proprioception at each
//! observation step, with learned position embeddings, optionally fused by transformer blocks.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

use super::activation::silu;
use super::attention::Block;
use super::linear::{Linear, linear};
use super::norm::{LayerNorm, layer_norm};
use super::vision::ViewEncoder;
use crate::config::DiffusionConfig;

/// Encodes observation histories into tokens: per step one token per view and one for the
/// proprioception, with learned position embeddings, fused by `encoder_layers` transformer
/// blocks when `fuse` is set.
#[derive(Debug, Clone)]
pub struct ObsEncoder {
    views: Vec<ViewEncoder>,
    proprio_in: Linear,
    proprio_out: Linear,
    position: Tensor,
    blocks: Vec<Block>,
    norm: LayerNorm,
}

impl ObsEncoder {
    /// The encoder of `config`; `fuse` adds the transformer encoder layers.
    pub fn new(config: &DiffusionConfig, fuse: bool, vb: VarBuilder) -> Result<Self> {
        let w = config.width;
        let views = (0..config.views.len())
            .map(|v| {
                ViewEncoder::new(
                    &config.encoder_channels,
                    config.groups,
                    config.keypoints,
                    w,
                    vb.pp(format!("view{v}")),
                )
            })
            .collect::<Result<Vec<_>>>()?;
        let tokens = config.obs_steps * (config.views.len() + 1);
        let layers = if fuse { config.encoder_layers } else { 0 };
        Ok(Self {
            views,
            proprio_in: linear(config.proprio_dim, w, vb.pp("proprio_in"))?,
            proprio_out: linear(w, w, vb.pp("proprio_out"))?,
            position: vb.get_with_hints((1, tokens, w), "position", Init::Randn { mean: 0.0, stdev: 0.02 })?,
            blocks: (0..layers)
                .map(|l| Block::new(w, config.heads, false, vb.pp(format!("block{l}"))))
                .collect::<Result<_>>()?,
            norm: layer_norm(w, 1e-5, vb.pp("norm"))?,
        })
    }

    /// `(B, T * (V + 1), W)` tokens of images `(B, T, V, 3, H, W)` in [0, 1] and proprioception
    /// `(B, T, P)` (normalised).
    pub fn forward(&self, images: &Tensor, proprio: &Tensor) -> Result<Tensor> {
        let &[b, t, v, c, h, w] = images.dims() else {
            // images are (B, T, V, 3, H, W)
            return Err(candle_core::Error::UnexpectedNumberOfDims {
                expected: 6,
                got: images.rank(),
                shape: images.shape().clone(),
            });
        };
        let mut per_view = Vec::with_capacity(v);
        for (k, encoder) in self.views.iter().enumerate() {
            let view = images.narrow(2, k, 1)?.reshape((b * t, c, h, w))?;
            per_view.push(encoder.forward(&view)?.reshape((b, t, 1, ()))?);
        }
        let p = self.proprio_out.forward(&silu(&self.proprio_in.forward(proprio)?)?)?.unsqueeze(2)?;
        per_view.push(p);
        let tokens = Tensor::cat(&per_view, 2)?;
        let (_, _, n, width) = tokens.dims4()?;
        let mut x = tokens.reshape((b, t * n, width))?.broadcast_add(&self.position)?;
        for block in &self.blocks {
            x = block.forward(&x, None)?;
        }
        self.norm.forward(&x)
    }
}
