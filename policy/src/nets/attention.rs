//! Multi-head attention and the pre-norm transformer blocks built from it.

use candle_core::{Module, Result, Tensor};
use candle_nn::VarBuilder;

use super::attention_op::scaled_dot_product_attention;
use super::linear::{Linear, linear};

use super::activation::gelu;
use super::norm::{LayerNorm, layer_norm};

/// Multi-head attention of queries `x` over keys and values `memory`.
#[derive(Debug, Clone)]
pub struct MultiHeadAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    heads: usize,
}

impl MultiHeadAttention {
    /// Attention of `width` features in `heads` heads.
    pub fn new(width: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            q: linear(width, width, vb.pp("q"))?,
            k: linear(width, width, vb.pp("k"))?,
            v: linear(width, width, vb.pp("v"))?,
            out: linear(width, width, vb.pp("out"))?,
            heads,
        })
    }

    /// `(B, N, W)` queries over `(B, M, W)` memory.
    pub fn forward(&self, x: &Tensor, memory: &Tensor) -> Result<Tensor> {
        let (q, k, v) = (self.q.forward(x)?, self.k.forward(memory)?, self.v.forward(memory)?);
        self.out.forward(&scaled_dot_product_attention(&q, &k, &v, self.heads)?)
    }
}

/// A two-layer feed-forward network with GELU.
#[derive(Debug, Clone)]
struct FeedForward {
    up: Linear,
    down: Linear,
}

impl FeedForward {
    fn new(width: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self { up: linear(width, 4 * width, vb.pp("up"))?, down: linear(4 * width, width, vb.pp("down"))? })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.down.forward(&gelu(&self.up.forward(x)?)?)
    }
}

/// Pre-norm block: self-attention, optional cross-attention to a memory, feed-forward.
#[derive(Debug, Clone)]
pub struct Block {
    norm1: LayerNorm,
    attention: MultiHeadAttention,
    cross: Option<(LayerNorm, MultiHeadAttention)>,
    norm2: LayerNorm,
    ffn: FeedForward,
}

impl Block {
    /// A block; with `cross` it also attends to a memory.
    pub fn new(width: usize, heads: usize, cross: bool, vb: VarBuilder) -> Result<Self> {
        let cross = if cross {
            Some((
                layer_norm(width, 1e-5, vb.pp("cross_norm"))?,
                MultiHeadAttention::new(width, heads, vb.pp("cross"))?,
            ))
        } else {
            None
        };
        Ok(Self {
            norm1: layer_norm(width, 1e-5, vb.pp("norm1"))?,
            attention: MultiHeadAttention::new(width, heads, vb.pp("attention"))?,
            cross,
            norm2: layer_norm(width, 1e-5, vb.pp("norm2"))?,
            ffn: FeedForward::new(width, vb.pp("ffn"))?,
        })
    }

    /// The block applied to `(B, N, W)` tokens, attending to `memory` if it has cross-attention.
    pub fn forward(&self, x: &Tensor, memory: Option<&Tensor>) -> Result<Tensor> {
        let h = self.norm1.forward(x)?;
        let mut x = (x + self.attention.forward(&h, &h)?)?;
        if let (Some((norm, cross)), Some(memory)) = (&self.cross, memory) {
            x = (&x + cross.forward(&norm.forward(&x)?, memory)?)?;
        }
        &x + self.ffn.forward(&self.norm2.forward(&x)?)?
    }
}
