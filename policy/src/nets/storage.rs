//! The f32 values behind the CPU storage that candle hands a custom op.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, Layout, Result, Storage, Tensor};

/// All f32 values of `storage`, or an error naming `op`.
pub(crate) fn f32_values<'a>(storage: &'a CpuStorage, op: &str) -> Result<&'a [f32]> {
    match storage {
        CpuStorage::F32(values) => Ok(values),
        other => candle_core::bail!("{op} takes f32 tensors, got {:?}", other.dtype()),
    }
}

/// The f32 values of `storage` under a contiguous `layout`, or an error naming `op`.
pub(crate) fn contiguous_f32<'a>(storage: &'a CpuStorage, layout: &Layout, op: &str) -> Result<&'a [f32]> {
    let values = f32_values(storage, op)?;
    match layout.contiguous_offsets() {
        Some((start, end)) => Ok(&values[start..end]),
        None => candle_core::bail!("{op} takes contiguous tensors"),
    }
}

/// The f32 values of the three contiguous tensors a `CustomOp3` receives, or an error naming
/// `op`.
pub(crate) fn three_contiguous_f32<'a>(
    op: &str,
    (s1, l1): (&'a CpuStorage, &Layout),
    (s2, l2): (&'a CpuStorage, &Layout),
    (s3, l3): (&'a CpuStorage, &Layout),
) -> Result<(&'a [f32], &'a [f32], &'a [f32])> {
    Ok((contiguous_f32(s1, l1, op)?, contiguous_f32(s2, l2, op)?, contiguous_f32(s3, l3, op)?))
}

/// The gradients a backward op packed into one vector, in order, split off and shaped as
/// `shapes` (one per gradient).
pub(crate) fn unpack_gradients<const N: usize>(packed: &Tensor, shapes: [&[usize]; N]) -> Result<[Option<Tensor>; N]> {
    let mut gradients: [Option<Tensor>; N] = std::array::from_fn(|_| None);
    let mut start = 0;
    for (gradient, shape) in gradients.iter_mut().zip(shapes) {
        let len = shape.iter().product();
        *gradient = Some(packed.narrow(0, start, len)?.reshape(shape)?);
        start += len;
    }
    Ok(gradients)
}

/// Calls `f` with the f32 values of contiguous CPU tensor `t`, read in place, or fails naming
/// `op`.
pub(crate) fn with_contiguous_f32<R>(t: &Tensor, op: &str, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    let (storage, layout) = t.storage_and_layout();
    let Storage::Cpu(storage) = &*storage else {
        candle_core::bail!("{op} runs on the CPU");
    };
    Ok(f(contiguous_f32(storage, layout, op)?))
}
