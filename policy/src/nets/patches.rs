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
use multiversion::multiversion;

use super::phase_planes::{Stride2Sizes, stride2_patch_adjoint, stride2_patches};
use super::storage::{contiguous_f32, f32_values};

/// The kernel and stride of a patch extraction, padding `kernel / 2` before each axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatchGeometry {
    /// Kernel rows (odd).
    pub kh: usize,
    /// Kernel columns (odd).
    pub kw: usize,
    /// Stride along both axes.
    pub stride: usize,
}

impl PatchGeometry {
    /// Output size of an input axis of `size`: `ceil(size / stride)`.
    fn out(&self, size: usize) -> usize {
        (size - 1) / self.stride + 1
    }

    /// The outputs `o` (of `outputs`) whose tap `d` of a kernel of `k` reads inside `size`,
    /// and the input index of the first: `o * stride + d - k / 2` for `o` in the range.
    fn inside(&self, d: usize, k: usize, size: usize, outputs: usize) -> (std::ops::Range<usize>, usize) {
        let s = self.stride;
        let first = (k / 2).saturating_sub(d).div_ceil(s);
        // one past the last output whose input index o s + d - k/2 is at most size - 1
        let end = match (size - 1 + k / 2).checked_sub(d) {
            Some(reach) => (reach / s + 1).min(outputs),
            None => 0,
        };
        if end <= first {
            return (0..0, 0);
        }
        (first..end, first * s + d - k / 2)
    }
}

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

/// Appends to `out` the row `row[j] = plane[j + shift]` (zero where `j + shift` is outside the
/// plane), as long as the plane.
fn push_shifted(out: &mut Vec<f32>, plane: &[f32], shift: isize) {
    let (start, len) = (out.len(), plane.len());
    let skip = shift.unsigned_abs().min(len);
    if shift < 0 {
        out.resize(start + skip, 0.0);
        out.extend_from_slice(&plane[..len - skip]);
    } else {
        out.extend_from_slice(&plane[skip..]);
        out.resize(start + len, 0.0);
    }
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

/// `dst[j + shift] += row[j]` for every `j` of `row` whose target is in `dst` (the two the same
/// length).
fn add_shifted(dst: &mut [f32], row: &[f32], shift: isize) {
    let len = dst.len();
    let skip = shift.unsigned_abs().min(len);
    let (targets, values) =
        if shift < 0 { (&mut dst[..len - skip], &row[skip..]) } else { (&mut dst[skip..], &row[..len - skip]) };
    for (pixel, &value) in targets.iter_mut().zip(values) {
        *pixel += value;
    }
}

/// `dst[j + shift] += row[j] & inside[j % image]` for every `j` of `row` whose target is in
/// `dst` (`row` and `dst` the same length, `inside` one image long): one pass, image by image.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn add_shifted_masked(dst: &mut [f32], row: &[f32], shift: isize, inside: &[u32]) {
    let image = inside.len();
    let len = row.len() as isize;
    // the positions j with 0 <= j + shift < len
    let (first, end) = ((-shift).clamp(0, len) as usize, (len - shift).clamp(0, len) as usize);
    for start in (0..row.len()).step_by(image) {
        let (a, b) = (start.max(first), (start + image).min(end));
        if a >= b {
            continue;
        }
        let targets = &mut dst[a.wrapping_add_signed(shift)..b.wrapping_add_signed(shift)];
        // plain loops: see `activation::activate`
        for ((pixel, &value), &mask) in targets.iter_mut().zip(&row[a..b]).zip(&inside[a - start..b - start]) {
            *pixel += f32::from_bits(value.to_bits() & mask);
        }
    }
}

/// Images of fewer values than this have their taps' masks repeated over a whole row
/// (`Tap::over_images`).
const SHORT_IMAGE: usize = 64;

/// One kernel tap over planes of images `h` by `w` (at stride 1 the channel planes, at stride 2
/// the phase planes of `phase_planes`): the offset from an output position to the value it
/// reads, and which positions of an image read inside it.
pub(super) struct Tap {
    shift: isize,
    /// Per position of an image: all ones where it reads inside, zero where it reads the
    /// padding (a bit mask, so that masking is one AND per value and vectorises).
    inside: Vec<u32>,
    /// Every position reads inside (no masking needed).
    reads_only_inside: bool,
}

impl Tap {
    fn new(g: PatchGeometry, tap: usize, (h, w): (usize, usize)) -> Self {
        let (dy, dx) = (tap / g.kw, tap % g.kw);
        let (lines, _) = g.inside(dy, g.kh, h, h);
        let (xs, _) = g.inside(dx, g.kw, w, w);
        let shift = (dy as isize - (g.kh / 2) as isize) * w as isize + dx as isize - (g.kw / 2) as isize;
        let inside =
            (0..h * w).map(|p| if lines.contains(&(p / w)) && xs.contains(&(p % w)) { u32::MAX } else { 0 }).collect();
        Self::with_mask(shift, inside)
    }

    /// The kernel's taps in order over rows of `images` images `h` by `w` (`over_images`).
    fn all(g: PatchGeometry, (h, w): (usize, usize), images: usize) -> Vec<Self> {
        (0..g.kh * g.kw).map(|tap| Self::new(g, tap, (h, w)).over_images(images)).collect()
    }

    /// A tap with `shift` whose positions read inside where `inside` is all ones.
    pub(super) fn with_mask(shift: isize, inside: Vec<u32>) -> Self {
        let reads_only_inside = inside.iter().all(|&m| m != 0);
        Self { shift, inside, reads_only_inside }
    }

    /// The same tap for rows of `images` consecutive images: where one image is shorter than
    /// `SHORT_IMAGE` values, its mask repeated over all of them, so that the masked loops run
    /// once over a row instead of once per image (a row of 16 action sequences 8 steps long
    /// cost 16 loops of 8, most of the U-Net's patches and their adjoint).
    pub(super) fn over_images(mut self, images: usize) -> Self {
        if !self.reads_only_inside && self.inside.len() < SHORT_IMAGE && images > 0 {
            self.inside = self.inside.repeat(images);
        }
        self
    }

    /// Appends to `out` this tap's patch row of `plane`: the plane shifted, the entries that read
    /// outside their image zeroed.
    pub(super) fn push_row(&self, out: &mut Vec<f32>, plane: &[f32]) {
        let start = out.len();
        push_shifted(out, plane, self.shift);
        if !self.reads_only_inside && !self.inside.is_empty() {
            mask_images(&mut out[start..], &self.inside);
        }
    }

    /// The adjoint of `push_row`: adds this tap's patch row `row` back onto `plane`, the entries
    /// that read outside their image masked to zero.
    pub(super) fn add_row(&self, plane: &mut [f32], row: &[f32]) {
        if self.reads_only_inside {
            add_shifted(plane, row, self.shift);
        } else {
            add_shifted_masked(plane, row, self.shift, &self.inside);
        }
    }
}

/// `value & mask` for each value of each image of `row`, `mask` one image long: the value
/// itself or +0.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn mask_images(row: &mut [f32], mask: &[u32]) {
    for image in row.chunks_exact_mut(mask.len()) {
        for (value, &mask) in image.iter_mut().zip(mask) {
            *value = f32::from_bits(value.to_bits() & mask);
        }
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
