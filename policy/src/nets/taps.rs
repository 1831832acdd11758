//! The pieces that the stride-1 patches (`patches`) and the stride-2 ones (`phase_planes`)
//! share: a patch extraction's geometry, and a kernel tap as a shifted copy of a plane with the
//! entries that read the padding masked (and its adjoint, a shifted masked sum).

use multiversion::multiversion;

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
    pub(super) fn out(&self, size: usize) -> usize {
        (size - 1) / self.stride + 1
    }

    /// The outputs `o` (of `outputs`) whose tap `d` of a kernel of `k` reads inside `size`,
    /// and the input index of the first: `o * stride + d - k / 2` for `o` in the range.
    pub(super) fn inside(&self, d: usize, k: usize, size: usize, outputs: usize) -> (std::ops::Range<usize>, usize) {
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
    pub(super) fn all(g: PatchGeometry, (h, w): (usize, usize), images: usize) -> Vec<Self> {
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
