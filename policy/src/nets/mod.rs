//! The networks of the policies, in candle: the observation encoder (a per-view conv encoder
//! with GroupNorm, attention blocks), the diffusion-step embedding, and behind the
//! [`denoiser::Denoiser`] trait M4Diffuser's cross-attention transformer and Diffusion Policy's
//! 1-D conditional U-Net; and the fused ops they train with
//! (im2col, activations, attention, row bias, FiLM, layer norm, GroupNorm with SiLU, spatial
//! softmax), each with its own backward.

pub mod activation;
pub mod attention;
pub mod attention_op;
pub mod conv;
pub mod denoiser;
pub mod embedding;
mod exponential;
pub mod film;
pub mod group_norm_silu;
pub mod keypose;
mod lanes;
pub mod linear;
pub mod norm;
pub mod obs_encoder;
pub mod patches;
mod phase_planes;
pub mod product;
pub mod row_bias;
pub mod spatial_softmax;
pub mod standardise;
pub(crate) mod storage;
mod taps;
pub mod transformer;
pub mod unet;
pub mod vision;

#[cfg(test)]
mod test_support;
