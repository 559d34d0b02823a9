//! The inclined axis: one linear least-squares problem over the whole image,
//! `min ½‖A f − b‖² + ½λ‖∇f‖², f ≥ 0`, solved by FISTA (accelerated projected gradient).
//!
//! `f` is the radial profile `f(a, ρ)` on a grid one working voxel apart; `A` revolves it
//! into the volume (bilinear in `(a, ρ)` at each voxel centre) and integrates each voxel
//! column along z, which is the renderer's exact line integral for the reconstruction's
//! view (see the module docs of `reconstruct`). The solve runs at a working resolution of
//! at most [`WORK_MAX`] voxels on a side, so its cost is bounded; the profile is then
//! resampled to the output's voxel spacing (the line-of-sight scaling that follows puts
//! the photograph's own detail back at full resolution).

use super::photo::Plane;
use super::{Geometry, Profile};

/// Longest side of the working grid.
pub const WORK_MAX: usize = 64;
const ITERATIONS: usize = 300;
/// λ relative to the Lipschitz constant of `AᵀA`.
const SMOOTH: f32 = 2e-3;

/// One voxel's four profile entries (bilinear weights).
#[derive(Clone, Copy)]
struct Tap {
    base: u32,
    ta: f32,
    tr: f32,
}

/// The target on the working grid of `r`×`r` blocks: block means (the pixel values, not
/// sums: a working column's sum equals its pixel as a full column's does).
fn block_means(target: &Plane, g: &Geometry, r: usize, ww: usize, wh: usize) -> Vec<[f32; 3]> {
    let mut b = vec![[0.0f32; 3]; ww * wh];
    for row in 0..wh {
        for col in 0..ww {
            let (mut acc, mut cnt) = ([0.0f32; 3], 0.0f32);
            for rr in row * r..((row + 1) * r).min(g.height) {
                for cc in col * r..((col + 1) * r).min(g.width) {
                    let v = target.get(cc, rr);
                    for c in 0..3 {
                        acc[c] += v[c];
                    }
                    cnt += 1.0;
                }
            }
            b[row * ww + col] = acc.map(|a| a / cnt);
        }
    }
    b
}

/// Adds the smoothness term's gradient at `y`: λ times the grid Laplacian (first
/// differences along a and ρ, free boundaries) of the `na`×`nr` profile.
fn add_smoothness(grad: &mut [f32], y: &[f32], na: usize, nr: usize, lambda: f32) {
    for ia in 0..na {
        for ir in 0..nr {
            let i = ia * nr + ir;
            let mut lap = 0.0;
            if ia > 0 {
                lap += y[i] - y[i - nr];
            }
            if ia + 1 < na {
                lap += y[i] - y[i + nr];
            }
            if ir > 0 {
                lap += y[i] - y[i - 1];
            }
            if ir + 1 < nr {
                lap += y[i] - y[i + 1];
            }
            grad[i] += lambda * lap;
        }
    }
}

pub fn inclined(target: &Plane, g: &Geometry, depth: usize, progress: &dyn Fn(&str)) -> Profile {
    let longest = g.width.max(g.height).max(depth);
    let r = longest.div_ceil(WORK_MAX).max(1);
    let rf = r as f32;
    let (ww, wh, wd) = (g.width.div_ceil(r), g.height.div_ceil(r), depth.div_ceil(r));
    let b = block_means(target, g, r, ww, wh);
    let wg = Geometry {
        width: ww,
        height: wh,
        centre_px: [g.centre_px[0] / rf, g.centre_px[1] / rf],
        axis: g.axis,
    };
    let (a0, a1, r1) = wg.extent(wd as f32 / 2.0);
    let a_min = a0.floor() - 1.0;
    let na = (a1.ceil() - a_min) as usize + 2;
    let nr = r1.ceil() as usize + 2;
    let mut taps = Vec::with_capacity(ww * wh * wd);
    for j in 0..wh {
        for i in 0..ww {
            for k in 0..wd {
                let p = wg.position(i, j, k as f32 + 0.5 - wd as f32 / 2.0);
                let (a, rho) = wg.cylindrical(p);
                let fa = a - a_min;
                let ia = (fa.floor() as usize).min(na - 2);
                let ir = (rho.floor() as usize).min(nr - 2);
                taps.push(Tap {
                    base: (ia * nr + ir) as u32,
                    ta: fa - ia as f32,
                    tr: rho - ir as f32,
                });
            }
        }
    }
    let np = na * nr;
    // Columns in the order of `taps`: column (i, j) is j·ww + i, rows j upwards; the
    // target's rows run downwards.
    let col_target = |col: usize| {
        let (j, i) = (col / ww, col % ww);
        b[(wh - 1 - j) * ww + i]
    };
    let forward = |f: &[f32], out: &mut [f32]| {
        for (col, o) in out.iter_mut().enumerate() {
            let mut s = 0.0;
            for t in &taps[col * wd..(col + 1) * wd] {
                let base = t.base as usize;
                let lo = f[base] * (1.0 - t.tr) + f[base + 1] * t.tr;
                let hi = f[base + nr] * (1.0 - t.tr) + f[base + nr + 1] * t.tr;
                s += lo * (1.0 - t.ta) + hi * t.ta;
            }
            *o = s;
        }
    };
    let adjoint = |res: &[f32], out: &mut [f32]| {
        out.fill(0.0);
        for (col, &rv) in res.iter().enumerate() {
            if rv == 0.0 {
                continue;
            }
            for t in &taps[col * wd..(col + 1) * wd] {
                let base = t.base as usize;
                out[base] += rv * (1.0 - t.ta) * (1.0 - t.tr);
                out[base + 1] += rv * (1.0 - t.ta) * t.tr;
                out[base + nr] += rv * t.ta * (1.0 - t.tr);
                out[base + nr + 1] += rv * t.ta * t.tr;
            }
        }
    };
    // Lipschitz constant of AᵀA by power iteration.
    let ncol = ww * wh;
    let mut v = vec![1.0f32; np];
    let mut av = vec![0.0f32; ncol];
    let mut atav = vec![0.0f32; np];
    let mut lip = 1.0f32;
    for _ in 0..30 {
        forward(&v, &mut av);
        adjoint(&av, &mut atav);
        let norm = atav.iter().map(|x| x * x).sum::<f32>().sqrt();
        let vn = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        if norm == 0.0 {
            break;
        }
        lip = norm / vn;
        v.iter_mut().zip(&atav).for_each(|(a, b)| *a = b / norm);
    }
    let lambda = SMOOTH * lip;
    let step = 1.0 / (1.01 * lip + 8.0 * lambda);

    let mut profile = Profile::zeros(a_min, na, nr);
    for c in 0..3 {
        progress(&format!("inclined solve, channel {} of 3", c + 1));
        let bc: Vec<f32> = (0..ncol).map(|col| col_target(col)[c]).collect();
        let mut x = vec![0.0f32; np];
        let mut y = x.clone();
        let mut grad = vec![0.0f32; np];
        let mut res = vec![0.0f32; ncol];
        let mut t = 1.0f32;
        for _ in 0..ITERATIONS {
            forward(&y, &mut res);
            res.iter_mut().zip(&bc).for_each(|(r, b)| *r -= b);
            adjoint(&res, &mut grad);
            add_smoothness(&mut grad, &y, na, nr, lambda);
            let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            let beta = (t - 1.0) / t_next;
            for i in 0..np {
                let xn = (y[i] - step * grad[i]).max(0.0);
                y[i] = xn + beta * (xn - x[i]);
                x[i] = xn;
            }
            t = t_next;
        }
        for (p, xv) in profile.data.iter_mut().zip(&x) {
            p[c] = *xv;
        }
    }

    // Resample to the output's voxel spacing: a full voxel is 1/r of a working one, and so
    // is its share of a column's sum.
    let (fa0, fa1, fr1) = g.extent(depth as f32 / 2.0);
    let f_min = fa0.floor() - 1.0;
    let fna = (fa1.ceil() - f_min) as usize + 2;
    let fnr = fr1.ceil() as usize + 2;
    let mut full = Profile::zeros(f_min, fna, fnr);
    for ia in 0..fna {
        for ir in 0..fnr {
            let a = (f_min + ia as f32) / rf;
            let v = profile.at(a, ir as f32 / rf);
            full.data[ia * fnr + ir] = v.map(|x| x / rf);
        }
    }
    full
}
