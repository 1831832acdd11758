//! Convolution patches (im2col) as one candle op with its own backward pass.
//!
//! `Patches` turns channel-major images `(C, B, H, W)` into the columns of a convolution's
//! matrix product, `(C * kh * kw, B * Ho * Wo)`, zero-padded by `kh / 2` and `kw / 2` on the
//! leading side and read with a stride. Its gradient is the adjoint, `PatchAdjoint` (col2im),
//! which adds every column entry back onto the pixel it was read from. Built from candle's
//! ops instead (a pad, one narrow per kernel tap and a stack), the same patches cost a padded
//! copy and one strided copy per tap forward, and backward a zero-filled padded image per tap
//! plus their sum: most of a training step of the small image encoders. candle has no im2col
//! with a backward pass (its `conv2d` backward runs through its own convolution kernels), so
//! this one is written here. At stride 1 each patch row is a shifted copy of a channel plane,
//! at stride 2 one of a phase plane (`phase_planes`). Both directions run on the calling thread
//! (the trainer spreads micro-batches over the threads).

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use super::phase_planes::{Stride2Sizes, stride2_patch_adjoint, stride2_patches};
use super::storage::{contiguous_f32, f32_values};
pub use super::taps::PatchGeometry;
use super::taps::Tap;

/// The patches of channel-major images `x` `(C, B, H, W)` (any strides): `(C kh kw, B Ho Wo)`,
/// rows in `(c, dy, dx)` order, columns in `(b, oy, ox)` order.
pub fn patches(x: &Tensor, geometry: PatchGeometry) -> Result<Tensor> {
    if geometry.kh.is_multiple_of(2) || geometry.kw.is_multiple_of(2) || geometry.stride == 0 {
        candle_core::bail!("patches need odd kernels and a positive stride, got {geometry:?}");
    }
    if (geometry.kh, geometry.kw, geometry.stride) == (1, 1, 1) {
        // a single tap that reads every pixel: the images themselves, without a copy where
        // they are contiguous
        let (c, b, h, w) = x.dims4()?;
        return x.reshape((c, b * h * w));
    }
    x.apply_op1(Patches(geometry))
}

struct Patches(PatchGeometry);

impl CustomOp1 for Patches {
    fn name(&self) -> &'static str {
        "patches"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let g = self.0;
        let src = f32_values(storage, self.name())?;
        let (c, b, h, w) = layout.shape().dims4()?;
        let &[sc, sb, sy, sx] = layout.stride() else { candle_core::bail!("patches take 4-D images") };
        let offset = layout.start_offset();
        // contiguous planes (a single row's stride is whatever the view says: sequences come
        // in as (C, B, 1, L) views)
        if g.stride == 1 && sx == 1 && (sy == w || h == 1) && sb == h * w {
            let planes = (0..c).map(|ci| &src[offset + ci * sc..][..b * h * w]);
            let out = shifted_planes(g, planes, (h, w));
            return Ok((CpuStorage::F32(out), Shape::from((c * g.kh * g.kw, b * h * w))));
        }
        let (ho, wo) = (g.out(h), g.out(w));
        let columns = b * ho * wo;
        if g.stride == 2 && sx == 1 && columns > 0 {
            let sizes = Stride2Sizes { b, h, w, ho, wo };
            let out = stride2_patches(g, src, (offset, sc, sb, sy), c, sizes);
            return Ok((CpuStorage::F32(out), Shape::from((c * g.kh * g.kw, columns))));
        }
        let mut out = vec![0f32; c * g.kh * g.kw * columns];
        if columns == 0 {
            return Ok((CpuStorage::F32(out), Shape::from((c * g.kh * g.kw, columns))));
        }
        // zeros stay where a tap reads the padding; each inside value is gathered along its line
        for (row, dst) in out.chunks_exact_mut(columns).enumerate() {
            let (ci, tap) = (row / (g.kh * g.kw), row % (g.kh * g.kw));
            let (dy, dx) = (tap / g.kw, tap % g.kw);
            let (lines, y0) = g.inside(dy, g.kh, h, ho);
            let (xs, x0) = g.inside(dx, g.kw, w, wo);
            if xs.is_empty() {
                continue;
            }
            let step = g.stride * sx;
            let reach = (xs.len() - 1) * step + 1;
            for (bi, image) in dst.chunks_exact_mut(ho * wo).enumerate() {
                for (k, oy) in lines.clone().enumerate() {
                    let first = offset + ci * sc + bi * sb + (y0 + k * g.stride) * sy + x0 * sx;
                    gather(&mut image[oy * wo..][xs.clone()], &src[first..][..reach], step);
                }
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((c * g.kh * g.kw, columns))))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let (c, b, h, w) = arg.dims4()?;
        let adjoint = PatchAdjoint { geometry: self.0, c, b, h, w };
        Ok(Some(grad_res.apply_op1(adjoint)?))
    }
}

/// col2im: columns `(C kh kw, B Ho Wo)` summed back onto `(C, B, H, W)`.
struct PatchAdjoint {
    geometry: PatchGeometry,
    c: usize,
    b: usize,
    h: usize,
    w: usize,
}

impl CustomOp1 for PatchAdjoint {
    fn name(&self) -> &'static str {
        "patch-adjoint"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let Self { geometry: g, c, b, h, w } = *self;
        let (ho, wo) = (g.out(h), g.out(w));
        let (rows, columns) = (c * g.kh * g.kw, b * ho * wo);
        if layout.shape().dims() != [rows, columns] {
            candle_core::bail!("patch adjoint expected ({rows}, {columns}) columns, got {:?}", layout.shape());
        }
        let src = contiguous_f32(storage, layout, self.name())?;
        let plane = b * h * w;
        let mut out = vec![0f32; c * plane];
        if g.stride == 1 {
            add_shifted_rows(g, src, (b, h, w), &mut out);
            return Ok((CpuStorage::F32(out), Shape::from((c, b, h, w))));
        }
        if g.stride == 2 {
            let out = stride2_patch_adjoint(g, src, c, Stride2Sizes { b, h, w, ho, wo });
            return Ok((CpuStorage::F32(out), Shape::from((c, b, h, w))));
        }
        for (ci, dst) in out.chunks_mut(plane.max(1)).enumerate() {
            for tap in 0..g.kh * g.kw {
                let (dy, dx) = (tap / g.kw, tap % g.kw);
                let (rows, y0) = g.inside(dy, g.kh, h, ho);
                let (xs, x0) = g.inside(dx, g.kw, w, wo);
                let row = &src[(ci * g.kh * g.kw + tap) * columns..][..columns];
                for bi in 0..b {
                    for (k, oy) in rows.clone().enumerate() {
                        let line = &mut dst[(bi * h + y0 + k * g.stride) * w + x0..];
                        let values = &row[(bi * ho + oy) * wo..][xs.clone()];
                        if g.stride == 1 {
                            for (pixel, &value) in line.iter_mut().zip(values) {
                                *pixel += value;
                            }
                        } else {
                            for (pixel, &value) in line.iter_mut().step_by(g.stride).zip(values) {
                                *pixel += value;
                            }
                        }
                    }
                }
            }
        }
        Ok((CpuStorage::F32(out), Shape::from((c, b, h, w))))
    }

    fn bwd(&self, _arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(grad_res.apply_op1(Patches(self.geometry))?))
    }
}

/// `line[k * step]` into `out[k]` for every `k` of `out`.
fn gather(out: &mut [f32], line: &[f32], step: usize) {
    if step == 1 {
        out.copy_from_slice(line);
    } else {
        for (value, &pixel) in out.iter_mut().zip(line.iter().step_by(step)) {
            *value = pixel;
        }
    }
}

/// Stride-1 patches of channel planes `(B, H, W)`, each contiguous: every patch row is its
/// channel's plane shifted by the tap's offset (one copy of the whole plane), then the
/// entries that read across an image's edge zeroed. Row by row and line by line, as the
/// general path goes, images of a few pixels a side cost a short copy per line.
fn shifted_planes<'a>(
    g: PatchGeometry,
    planes: impl ExactSizeIterator<Item = &'a [f32]>,
    (h, w): (usize, usize),
) -> Vec<f32> {
    // all of it at once: growing by a channel at a time copied what was there
    let (channels, mut planes) = (planes.len(), planes.peekable());
    let plane = planes.peek().map_or(0, |p| p.len());
    let taps = Tap::all(g, (h, w), plane / (h * w).max(1));
    let mut out = Vec::with_capacity(channels * taps.len() * plane);
    for channel in planes {
        for tap in &taps {
            tap.push_row(&mut out, channel);
        }
    }
    out
}

/// The adjoint of `shifted_planes`: each stride-1 patch row of `rows` `(C kh kw, B H W)`
/// added back onto its channel's plane in `out` `(C, B, H, W)` by one shifted sum over the
/// plane, the row's entries that read the padding masked to zero as they are added (so that
/// they add nothing); taps in order, as the general path adds them.
fn add_shifted_rows(g: PatchGeometry, rows: &[f32], (b, h, w): (usize, usize, usize), out: &mut [f32]) {
    let plane = b * h * w;
    if plane == 0 {
        return;
    }
    let taps = Tap::all(g, (h, w), b);
    for (row_index, row) in rows.chunks_exact(plane).enumerate() {
        let tap = &taps[row_index % taps.len()];
        let dst = &mut out[row_index / taps.len() * plane..][..plane];
        tap.add_row(dst, row);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    /// The patches by candle's own ops: pad, one narrow per tap, stack.
    fn by_narrows(x: &Tensor, g: PatchGeometry) -> Tensor {
        let (c, b, h, w) = x.dims4().unwrap();
        let s = g.stride;
        let (ho, wo) = (g.out(h), g.out(w));
        let padded =
            x.pad_with_zeros(2, g.kh / 2, g.kh / 2 + s).unwrap().pad_with_zeros(3, g.kw / 2, g.kw / 2 + s).unwrap();
        let mut taps = Vec::new();
        for dy in 0..g.kh {
            for dx in 0..g.kw {
                let window = padded.narrow(2, dy, s * ho).unwrap().narrow(3, dx, s * wo).unwrap();
                let picked =
                    window.reshape((c, b, ho, s, wo, s)).unwrap().narrow(3, 0, 1).unwrap().narrow(5, 0, 1).unwrap();
                taps.push(picked.reshape((c, b * ho * wo)).unwrap());
            }
        }
        Tensor::stack(&taps, 1).unwrap().reshape((c * g.kh * g.kw, b * ho * wo)).unwrap()
    }

    #[test]
    fn patches_and_their_gradient_match_pad_narrow_and_stack() {
        let device = Device::Cpu;
        let cases = [
            (3, 3, 1, 5, 6),
            (3, 3, 2, 7, 7),
            (3, 3, 2, 8, 5),
            (3, 3, 2, 1, 2),
            (3, 3, 1, 2, 1),
            (1, 5, 1, 1, 9),
            (1, 5, 2, 1, 2),
            (1, 3, 2, 1, 7),
            (1, 1, 1, 3, 4),
            (3, 3, 3, 7, 8),
            (5, 3, 2, 6, 9),
        ];
        for (kh, kw, stride, h, w) in cases {
            let g = PatchGeometry { kh, kw, stride };
            let x = Var::randn(0f32, 1.0, (2, 3, h, w), &device).unwrap();
            // a transposed view too: the op reads any strides; and sequences as the 1-D
            // convolutions pass them, a (C, B, 1, L) view of (C, B, L) (its row stride is 1)
            let mut inputs = vec![x.as_tensor().clone(), x.as_tensor().transpose(0, 1).unwrap()];
            if h == 1 {
                inputs.push(x.as_tensor().squeeze(2).unwrap().unsqueeze(2).unwrap());
            }
            for input in inputs {
                let (ours, reference) = (patches(&input, g).unwrap(), by_narrows(&input, g));
                assert_eq!(ours.dims(), reference.dims(), "{g:?}");
                let gap = (&ours - &reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                assert_eq!(gap, 0.0, "{g:?}: values");
                let projection = Tensor::randn(0f32, 1.0, ours.dims(), &device).unwrap();
                let grad = |y: Tensor| {
                    (y * &projection).unwrap().sum_all().unwrap().backward().unwrap().get(&x).unwrap().clone()
                };
                let (ga, gb) = (grad(ours), grad(reference));
                let gap = (ga - gb).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                assert!(gap < 1e-5, "{g:?}: gradients differ by {gap}");
            }
        }
    }

    #[test]
    fn even_kernels_and_a_zero_stride_are_refused() {
        let x = Tensor::zeros((1, 1, 4, 4), candle_core::DType::F32, &Device::Cpu).unwrap();
        assert!(patches(&x, PatchGeometry { kh: 2, kw: 3, stride: 1 }).is_err());
        assert!(patches(&x, PatchGeometry { kh: 3, kw: 3, stride: 0 }).is_err());
    }
}
