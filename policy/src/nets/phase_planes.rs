//! Stride-2 patches and their adjoint through phase planes.
//!
//! At stride 2, output `o` of a kernel tap `d` reads input `2 o + d - k / 2`: always the same
//! parity (phase) of the input, shifted by a whole number of outputs. Split into its phase
//! planes once (`(B, Ho, Wo)` each, the input's even or odd rows by its even or odd columns),
//! a channel's patch row for a tap is one shifted copy of one phase plane with the entries that
//! read the padding zeroed, as at stride 1 (`patches::shifted_planes`), instead of a strided
//! gather line by line (which took most of the first encoder layer's time). The adjoint adds
//! each row back onto its phase plane in the same order and interleaves the planes into the
//! image, so values and sums are those of the line-by-line path.

use super::taps::{PatchGeometry, Tap};

/// Where a kernel tap `d` of a `k`-long axis reads at stride 2: the input's parity and the
/// shift, in outputs, within that phase.
fn phase_and_shift(d: usize, k: usize) -> (usize, isize) {
    let offset = d as isize - (k / 2) as isize;
    (offset.rem_euclid(2) as usize, offset.div_euclid(2))
}

/// One tap of a stride-2 kernel over outputs `ho` by `wo`: its phase plane, and the shift into
/// it with the output positions that read inside (`Tap`).
struct PhaseTap {
    /// Row parity, column parity.
    phase: (usize, usize),
    tap: Tap,
}

impl PhaseTap {
    /// The tap for `images` images of outputs `ho` by `wo`.
    fn new(g: PatchGeometry, tap: usize, (ho, wo): (usize, usize), images: usize) -> Self {
        let (dy, dx) = (tap / g.kw, tap % g.kw);
        let ((pr, qy), (pc, qx)) = (phase_and_shift(dy, g.kh), phase_and_shift(dx, g.kw));
        let reads = |i: usize, q: isize, n: usize| (0..n as isize).contains(&(i as isize + q));
        let inside =
            (0..ho * wo).map(|p| if reads(p / wo, qy, ho) && reads(p % wo, qx, wo) { u32::MAX } else { 0 }).collect();
        Self { phase: (pr, pc), tap: Tap::with_mask(qy * wo as isize + qx, inside).over_images(images) }
    }

    /// The kernel's taps in order for the sizes `n`.
    fn all(g: PatchGeometry, n: Stride2Sizes) -> Vec<Self> {
        (0..g.kh * g.kw).map(|tap| Self::new(g, tap, (n.ho, n.wo), n.b)).collect()
    }

    fn plane_index(&self) -> usize {
        phase_index(self.phase.0, self.phase.1)
    }
}

/// Where the phase plane of row parity `pr` and column parity `pc` is among the four.
fn phase_index(pr: usize, pc: usize) -> usize {
    pr * 2 + pc
}

/// The sizes of a stride-2 patch extraction: images, input rows and columns, output rows and
/// columns.
#[derive(Clone, Copy)]
pub(crate) struct Stride2Sizes {
    pub(crate) b: usize,
    pub(crate) h: usize,
    pub(crate) w: usize,
    pub(crate) ho: usize,
    pub(crate) wo: usize,
}

impl Stride2Sizes {
    fn phase_len(&self) -> usize {
        self.b * self.ho * self.wo
    }
}

/// The four phase planes `(B, Ho, Wo)` of one channel, read from `src` at `first` with image
/// stride `sb` and row stride `sy` (columns contiguous), in (row parity, column parity) order.
fn phase_planes(src: &[f32], first: usize, (sb, sy): (usize, usize), n: Stride2Sizes) -> [Vec<f32>; 4] {
    let mut planes: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0f32; n.phase_len()]);
    for bi in 0..n.b {
        for y in 0..n.h {
            let row = &src[first + bi * sb + y * sy..][..n.w];
            let target = (bi * n.ho + y / 2) * n.wo;
            for pc in 0..2 {
                let plane = &mut planes[phase_index(y % 2, pc)];
                for (value, &pixel) in plane[target..target + n.wo].iter_mut().zip(row.iter().skip(pc).step_by(2)) {
                    *value = pixel;
                }
            }
        }
    }
    planes
}

/// Stride-2 patches `(C kh kw, B Ho Wo)` of channel-major images in `src` (channel `ci` at
/// `offset + ci * sc`, image stride `sb`, row stride `sy`, columns contiguous).
pub(crate) fn stride2_patches(
    g: PatchGeometry,
    src: &[f32],
    (offset, sc, sb, sy): (usize, usize, usize, usize),
    c: usize,
    n: Stride2Sizes,
) -> Vec<f32> {
    let taps = PhaseTap::all(g, n);
    let plane = n.phase_len();
    let mut out = Vec::with_capacity(c * taps.len() * plane);
    for ci in 0..c {
        let phases = phase_planes(src, offset + ci * sc, (sb, sy), n);
        for tap in &taps {
            tap.tap.push_row(&mut out, &phases[tap.plane_index()]);
        }
    }
    out
}

/// The adjoint of `stride2_patches`: patch rows `(C kh kw, B Ho Wo)` summed back onto
/// contiguous channel-major images `(C, B, H, W)`.
pub(crate) fn stride2_patch_adjoint(g: PatchGeometry, rows: &[f32], c: usize, n: Stride2Sizes) -> Vec<f32> {
    let taps = PhaseTap::all(g, n);
    let plane = n.phase_len();
    let image_plane = n.b * n.h * n.w;
    let mut out = vec![0f32; c * image_plane];
    if plane == 0 {
        return out;
    }
    for (ci, channel) in out.chunks_exact_mut(image_plane).enumerate() {
        let mut phases: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0f32; plane]);
        for (t, tap) in taps.iter().enumerate() {
            let row = &rows[(ci * taps.len() + t) * plane..][..plane];
            tap.tap.add_row(&mut phases[tap.plane_index()], row);
        }
        // interleave the phases back into the images
        for bi in 0..n.b {
            for y in 0..n.h {
                let line = &mut channel[(bi * n.h + y) * n.w..][..n.w];
                let source = (bi * n.ho + y / 2) * n.wo;
                for pc in 0..2 {
                    let phase = &phases[phase_index(y % 2, pc)][source..source + n.wo];
                    for (pixel, &value) in line.iter_mut().skip(pc).step_by(2).zip(phase) {
                        *pixel = value;
                    }
                }
            }
        }
    }
    out
}
