//! Multi-head attention and the pre-norm transformer blocks built from it.

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{VarBuilder, ops::softmax};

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

    fn split(&self, x: &Tensor) -> Result<Tensor> {
        let (b, n, w) = x.dims3()?;
        x.reshape((b, n, self.heads, w / self.heads))?.transpose(1, 2)?.contiguous()
    }

    /// `(B, N, W)` queries over `(B, M, W)` memory.
    pub fn forward(&self, x: &Tensor, memory: &Tensor) -> Result<Tensor> {
        let (b, n, w) = x.dims3()?;
        let q = self.split(&self.q.forward(x)?)?;
        let k = self.split(&self.k.forward(memory)?)?;
        let v = self.split(&self.v.forward(memory)?)?;
        let scale = 1.0 / ((w / self.heads) as f64).sqrt();
        // `ops::softmax`, not `softmax_last_dim`: the fused kernel has no backward, so queries
        // and keys would never learn
        let weights = softmax(&(q.matmul(&k.transpose(D::Minus2, D::Minus1)?.contiguous()?)? * scale)?, D::Minus1)?;
        let mixed = weights.matmul(&v)?.transpose(1, 2)?.contiguous()?.reshape((b, n, w))?;
        self.out.forward(&mixed)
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
