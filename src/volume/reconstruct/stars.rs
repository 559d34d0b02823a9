//! Field stars and diffraction spikes, found and painted out before the solve: a field
//! star left in would revolve about the axis into a ring or a shell.
//!
//! A star is a *point source*: a local maximum that stands well above a local median of the
//! image (the median of a window several times a star's size does not see the star, but
//! does see the nebula under it), that is bright against the image's noise, and whose
//! excess falls off within a few pixels (a knot of the nebula does not). Each is replaced
//! by a smooth fill from the ring of pixels around it (inverse-distance weights), so the
//! nebula under it carries on. A bright star with its own diffraction spikes fails the
//! all-round fall-off (the spikes cross the ring); away from the middle of the field, on
//! dark sky, it is taken when three quarters of the ring fall off, and painted out over a
//! disc that reaches past its spikes.
//!
//! The *central star* is the nebula's own: the brightest point source near the nebula's
//! centre (the flux centroid of the median image) is kept, and the axis passes through it.
//!
//! *Diffraction spikes* (the Red Rectangle): a telescope's spider makes a cross of four
//! thin rays at right angles through a bright star. They are looked for only around the
//! central star, as the orientation of such a cross with the strongest thin-ridge response
//! (a pixel against its neighbours two and a half pixels either side across the ray); an
//! arm that stands out is removed by interpolating across a strip a few pixels wide along
//! it, from just outside the star's core to where the ridge fades. The nebula's own
//! straight edges through the centre (the Red Rectangle's X) are broad, not thin, and not
//! at right angles, so the cross detector does not take them.
//!
//! Detection runs on a copy of at most [`WORK_MAX`] pixels on a side, so its cost is
//! bounded at any photograph size; removal runs at full size.

use super::photo::{Plane, sample_with};

/// Longest side of the working copy used for detection.
pub const WORK_MAX: usize = 256;

/// What [`remove`] found and did.
#[derive(Clone, Debug, PartialEq)]
pub struct Stars {
    /// Field stars painted out: `(col, row, radius)` in photograph pixels.
    pub removed: Vec<[f32; 3]>,
    /// The central star, kept: its position in photograph pixels (centre of the pixel at
    /// `+0.5`), if one was found.
    pub central: Option<[f32; 2]>,
    /// Diffraction-spike arms removed: `(angle from image right, counter-clockwise, in
    /// degrees; length in photograph pixels)`.
    pub spikes: Vec<[f32; 2]>,
    /// The flux centroid of the median image (photograph pixels), the nebula's centre when
    /// there is no central star.
    pub centroid: [f32; 2],
}

/// The flux centroid of a `ww`×`wh` image (pixel centres at +0.5), its middle when it is
/// all dark.
fn flux_centroid(image: &[f32], ww: usize, wh: usize) -> [f32; 2] {
    let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
    for r in 0..wh {
        for c in 0..ww {
            let m = f64::from(image[r * ww + c].max(0.0));
            sx += m * (c as f64 + 0.5);
            sy += m * (r as f64 + 0.5);
            sw += m;
        }
    }
    if sw > 0.0 {
        [(sx / sw) as f32, (sy / sw) as f32]
    } else {
        [ww as f32 / 2.0, wh as f32 / 2.0]
    }
}

/// Finds field stars, the central star and spikes in `img` (background already
/// subtracted) and paints the field stars and spikes out in place.
pub fn remove(img: &mut Plane) -> Stars {
    let k = img.width.max(img.height).div_ceil(WORK_MAX).max(1);
    let work = downsample_luma(img, k);
    let (ww, wh) = (work.width, work.height);
    let radius = (ww.min(wh) / 40).clamp(3, 8);
    let median = median_filter(&work.luma, ww, wh, radius);
    let resid: Vec<f32> = work.luma.iter().zip(&median).map(|(l, m)| l - m).collect();
    let sigma = robust_sigma(&resid).max(1.0 / 255.0);
    let field = Field {
        work: &work,
        median,
        resid,
        sigma,
        radius,
    };

    // The nebula's centre: flux centroid of the median image (stars do not move it).
    let centroid_w = flux_centroid(&field.median, ww, wh);
    let found = field.candidates();
    let central_w = field.central_star(centroid_w);

    let kf = k as f32;
    let mut stars = Stars {
        removed: Vec::new(),
        central: central_w.map(|c| [c.0 * kf, c.1 * kf]),
        spikes: Vec::new(),
        centroid: [centroid_w[0] * kf, centroid_w[1] * kf],
    };

    if let Some((cx, cy, cr, peak)) = central_w {
        if peak > 0.5 {
            let r1 = 0.45 * ww.min(wh) as f32;
            for (angle, length) in
                find_spikes(&work.luma, ww, wh, [cx, cy], cr + 2.0, r1, field.sigma)
            {
                erase_spike(
                    img,
                    [cx * kf, cy * kf],
                    angle,
                    (cr + 2.0) * kf,
                    length * kf,
                    1.5 * kf,
                );
                stars.spikes.push([angle, length * kf]);
            }
        }
    }
    for s in &found {
        let mut s = *s;
        if !s.4 {
            match field.spiked_star_radius(s, centroid_w) {
                Some(r) => s.2 = r,
                None => continue,
            }
        }
        // Nothing inside the central star's own disc is a field star.
        if let Some(c) = central_w
            && ((s.0 - c.0).powi(2) + (s.1 - c.1).powi(2)).sqrt() <= c.2 + 1.0
        {
            continue;
        }
        let (c, r, sr) = (s.0 * kf, s.1 * kf, (s.2 + 1.0) * kf);
        inpaint_disc(img, c, r, sr);
        stars.removed.push([c, r, sr]);
    }
    stars
}

/// The working image and what [`remove`] derives from it once: the median background,
/// the residual over it, its robust noise and the median's window radius (working pixels).
struct Field<'a> {
    work: &'a Work,
    median: Vec<f32>,
    resid: Vec<f32>,
    sigma: f32,
    radius: usize,
}

/// A local maximum that may be a star: (col, row, radius, peak, compact), in working
/// pixels.
type Candidate = (f32, f32, f32, f32, bool);

impl Field<'_> {
    /// Every strict local maximum standing out of the noise and the nebula, with the radius
    /// at which its excess falls off and whether that is within the median's window.
    fn candidates(&self) -> Vec<Candidate> {
        let (work, resid, median, sigma, radius) = (
            self.work,
            &self.resid[..],
            &self.median[..],
            self.sigma,
            self.radius,
        );
        let (ww, wh) = (work.width, work.height);
        let mut found = Vec::new(); // (col, row, radius, peak) in working pixels
        for r in 1..wh.saturating_sub(1) {
            for c in 1..ww.saturating_sub(1) {
                let i = r * ww + c;
                let l = work.luma[i];
                let excess = resid[i];
                if excess < (5.0 * sigma).max(0.03) || excess < 0.3 * median[i] {
                    continue;
                }
                // A strict maximum, ties broken towards the first pixel in reading order, so
                // a flat-topped (saturated) star is found once.
                let mut is_max = true;
                'n: for dr in -1i32..=1 {
                    for dc in -1i32..=1 {
                        if dr == 0 && dc == 0 {
                            continue;
                        }
                        let j = (r as i32 + dr) as usize * ww + (c as i32 + dc) as usize;
                        let before = dr < 0 || (dr == 0 && dc < 0);
                        if work.luma[j] > l || (before && work.luma[j] == l) {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
                if !is_max {
                    continue;
                }
                // The excess must fall to a small fraction of the peak all round within the
                // median's window: a star is compact; a knot of the nebula is not, and a thin
                // rim or filament keeps its excess along itself. Non-compact maxima stay
                // candidates for the central star only (it may be large and saturated).
                let mut star_r = None;
                for rr in 1..=3 * radius {
                    let ring = ring_max(resid, ww, wh, c as f32 + 0.5, r as f32 + 0.5, rr as f32);
                    if ring < 0.25 * excess {
                        star_r = Some(rr as f32);
                        break;
                    }
                }
                let compact = star_r.is_some_and(|sr| sr <= radius as f32);
                found.push((
                    c as f32 + 0.5,
                    r as f32 + 0.5,
                    star_r.unwrap_or(3.0 * radius as f32),
                    excess + median[i],
                    compact,
                ));
            }
        }
        found
    }

    /// The central star near `centroid_w`, if one stands out: (col, row, radius, peak).
    fn central_star(&self, centroid_w: [f32; 2]) -> Option<(f32, f32, f32, f32)> {
        let (work, resid, median, sigma, radius) = (
            self.work,
            &self.resid[..],
            &self.median[..],
            self.sigma,
            self.radius,
        );
        let (ww, wh) = (work.width, work.height);
        // The central star: the brightest spot (3×3 mean) near the centroid, nearness weighted
        // so that a bright knot off centre does not win over the star at the centre. It may be
        // large and saturated, so it is not held to the field stars' compactness.
        let near = 0.15 * ww.min(wh) as f32;
        let close = 0.05 * ww.min(wh) as f32;
        let mut best: Option<(f32, usize, usize)> = None;
        for r in 1..wh.saturating_sub(1) {
            for c in 1..ww.saturating_sub(1) {
                let d = ((c as f32 + 0.5 - centroid_w[0]).powi(2)
                    + (r as f32 + 0.5 - centroid_w[1]).powi(2))
                .sqrt();
                // A saturated core has no excess over its own median window: let it in too.
                let saturated = work.luma[r * ww + c] >= 0.85;
                if d >= near || (!saturated && resid[r * ww + c] < (5.0 * sigma).max(0.03)) {
                    continue;
                }
                let mut m = 0.0;
                for rr in r - 1..=r + 1 {
                    for cc in c - 1..=c + 1 {
                        m += work.luma[rr * ww + cc] / 9.0;
                    }
                }
                let score = m / (1.0 + (d / close).powi(2));
                if best.is_none_or(|b| score > b.0) {
                    best = Some((score, c, r));
                }
            }
        }
        // It must still be a star: standing out of the nebula around it and falling off all
        // round within three median windows (a bright rim or limb does not).
        best.and_then(|(_, c, r)| {
            let excess = resid[r * ww + c];
            let saturated = work.luma[r * ww + c] >= 0.85;
            if !saturated && excess < 0.1 * median[r * ww + c] {
                return None;
            }
            let (x, y) = (c as f32 + 0.5, r as f32 + 0.5);
            // Three quarters of the ring, not all of it: diffraction spikes cross it. A
            // saturated core (the Red Rectangle's) counts whatever surrounds it, its radius
            // where the luminance drops below saturation.
            let peak = work.luma[r * ww + c];
            (1..=3 * radius)
                .find(|&rr| ring_quantile(resid, ww, wh, x, y, rr as f32, 0.75) < 0.25 * excess)
                .or_else(|| {
                    (peak >= 0.85).then(|| {
                        (1..=3 * radius)
                            .find(|&rr| {
                                ring_quantile(&work.luma, ww, wh, x, y, rr as f32, 0.75)
                                    < 0.7 * peak
                            })
                            .unwrap_or(radius)
                    })
                })
                .map(|rr| (x, y, rr as f32, peak))
        })
    }

    /// The radius to paint out for a candidate that is not compact, or `None` when it is
    /// not a field star.
    fn spiked_star_radius(&self, s: Candidate, centroid_w: [f32; 2]) -> Option<f32> {
        let (resid, median, radius) = (&self.resid[..], &self.median[..], self.radius);
        let (ww, wh) = (self.work.width, self.work.height);
        // A bright star with diffraction spikes fails the all-round fall-off within the
        // median's window (its spikes cross the ring). It is still a field star if it
        // stands on dark sky (its excess is most of its peak; the nebula's bright knots
        // sit on bright gas), three quarters of the ring fall off within the window,
        // and everything, spikes included, within three windows: the disc painted out
        // then reaches over the spikes. (Spikes of the central star are found as a
        // cross instead; see the module docs.)
        let (x, y) = (s.0, s.1);
        let excess = s.3 - median[(y as usize) * ww + x as usize];
        // Only outside the middle of the field, where the nebula's own bright, compact
        // features (NGC 7009's ansae) are not.
        let outer = ((x - centroid_w[0]).powi(2) + (y - centroid_w[1]).powi(2)).sqrt()
            > 0.3 * ww.min(wh) as f32;
        let core = (1..=radius)
            .any(|rr| ring_quantile(resid, ww, wh, x, y, rr as f32, 0.75) < 0.25 * excess);
        let fade =
            (1..=3 * radius).find(|&rr| ring_max(resid, ww, wh, x, y, rr as f32) < 0.25 * excess);
        fade.filter(|_| s.3 > 0.5 && excess >= 0.5 * s.3 && core && outer)
            .map(|rr| rr as f32)
    }
}

struct Work {
    width: usize,
    height: usize,
    luma: Vec<f32>,
}

fn downsample_luma(img: &Plane, k: usize) -> Work {
    let (w, h) = (img.width.div_ceil(k), img.height.div_ceil(k));
    let mut luma = vec![0.0; w * h];
    for r in 0..h {
        for c in 0..w {
            let (mut s, mut n) = (0.0, 0.0);
            for rr in r * k..((r + 1) * k).min(img.height) {
                for cc in c * k..((c + 1) * k).min(img.width) {
                    let p = img.get(cc, rr);
                    s += (p[0] + p[1] + p[2]) / 3.0;
                    n += 1.0;
                }
            }
            luma[r * w + c] = s / n;
        }
    }
    Work {
        width: w,
        height: h,
        luma,
    }
}

/// Square-window median, the window clipped at the borders.
pub fn median_filter(v: &[f32], w: usize, h: usize, radius: usize) -> Vec<f32> {
    use rayon::prelude::*;
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(r, row)| {
        let mut buf = Vec::with_capacity((2 * radius + 1).pow(2));
        for (c, o) in row.iter_mut().enumerate() {
            buf.clear();
            for rr in r.saturating_sub(radius)..(r + radius + 1).min(h) {
                for cc in c.saturating_sub(radius)..(c + radius + 1).min(w) {
                    buf.push(v[rr * w + cc]);
                }
            }
            let mid = buf.len() / 2;
            *o = *buf.select_nth_unstable_by(mid, f32::total_cmp).1;
        }
    });
    out
}

/// 1.4826 × the median absolute deviation: the noise's σ, blind to stars and nebula.
fn robust_sigma(v: &[f32]) -> f32 {
    let mut a: Vec<f32> = v.to_vec();
    let mid = a.len() / 2;
    let med = *a.select_nth_unstable_by(mid, f32::total_cmp).1;
    let mut dev: Vec<f32> = v.iter().map(|x| (x - med).abs()).collect();
    1.4826 * *dev.select_nth_unstable_by(mid, f32::total_cmp).1
}

fn ring_quantile(v: &[f32], w: usize, h: usize, cx: f32, cy: f32, r: f32, q: f32) -> f32 {
    let n = (8.0 * r).ceil() as usize;
    let mut s: Vec<f32> = (0..n)
        .map(|t| {
            let a = t as f32 / n as f32 * std::f32::consts::TAU;
            sample_with(
                w,
                h,
                cx + r * a.cos(),
                cy + r * a.sin(),
                |c, rr| v[rr * w + c],
                0.0,
            )
        })
        .collect();
    let k = ((q * n as f32) as usize).min(n - 1);
    *s.select_nth_unstable_by(k, f32::total_cmp).1
}

fn ring_max(v: &[f32], w: usize, h: usize, cx: f32, cy: f32, r: f32) -> f32 {
    let n = (8.0 * r).ceil() as usize;
    let mut m = f32::MIN;
    for t in 0..n {
        let a = t as f32 / n as f32 * std::f32::consts::TAU;
        m = m.max(sample_with(
            w,
            h,
            cx + r * a.cos(),
            cy + r * a.sin(),
            |c, rr| v[rr * w + c],
            0.0,
        ));
    }
    m
}

/// Replaces the disc of radius `r` around `(cx, cy)` with an inverse-distance-weighted fill
/// from the ring of pixels just outside it.
fn inpaint_disc(img: &mut Plane, cx: f32, cy: f32, r: f32) {
    let (w, h) = (img.width as i64, img.height as i64);
    let outer = r + 2.0;
    let c0 = ((cx - outer).floor() as i64).max(0);
    let c1 = ((cx + outer).ceil() as i64).min(w - 1);
    let r0 = ((cy - outer).floor() as i64).max(0);
    let r1 = ((cy + outer).ceil() as i64).min(h - 1);
    let dist =
        |c: i64, rr: i64| ((c as f32 + 0.5 - cx).powi(2) + (rr as f32 + 0.5 - cy).powi(2)).sqrt();
    let mut ring = Vec::new();
    for rr in r0..=r1 {
        for c in c0..=c1 {
            let d = dist(c, rr);
            if d > r && d <= outer {
                ring.push((
                    c as f32 + 0.5,
                    rr as f32 + 0.5,
                    img.get(c as usize, rr as usize),
                ));
            }
        }
    }
    if ring.is_empty() {
        return;
    }
    for rr in r0..=r1 {
        for c in c0..=c1 {
            if dist(c, rr) > r {
                continue;
            }
            let (px, py) = (c as f32 + 0.5, rr as f32 + 0.5);
            let mut acc = [0.0f32; 3];
            let mut wsum = 0.0;
            for &(x, y, v) in &ring {
                let wgt = 1.0 / ((x - px).powi(2) + (y - py).powi(2)).max(0.25);
                for ch in 0..3 {
                    acc[ch] += wgt * v[ch];
                }
                wsum += wgt;
            }
            img.set(c as usize, rr as usize, acc.map(|a| a / wsum));
        }
    }
}

/// The arms of a diffraction cross around `centre` (working pixels): `(angle°, length)`.
fn find_spikes(
    luma: &[f32],
    w: usize,
    h: usize,
    centre: [f32; 2],
    r0: f32,
    r1: f32,
    sigma: f32,
) -> Vec<(f32, f32)> {
    let at = |x: f32, y: f32| sample_with(w, h, x, y, |c, r| luma[r * w + c], 0.0);
    // Ridge profile of one arm: the pixel against its neighbours 2.5 px either side.
    let profile = |deg: f32| -> Vec<f32> {
        let (s, c) = deg.to_radians().sin_cos();
        // Image rows run downwards: an angle counter-clockwise on screen is −y in rows.
        let (dx, dy) = (c, -s);
        let (nx, ny) = (-dy, dx);
        let mut out = Vec::new();
        let mut r = r0;
        while r < r1 {
            let (x, y) = (centre[0] + r * dx, centre[1] + r * dy);
            let mid = at(x, y);
            let side = 0.5 * (at(x + 2.5 * nx, y + 2.5 * ny) + at(x - 2.5 * nx, y - 2.5 * ny));
            out.push(mid - side);
            r += 1.0;
        }
        out
    };
    let mean = |p: &[f32]| p.iter().sum::<f32>() / p.len().max(1) as f32;
    let mut best = (f32::MIN, 0.0f32);
    let mut a = 0.0f32;
    while a < 90.0 {
        let score: f32 = (0..4).map(|m| mean(&profile(a + 90.0 * m as f32))).sum();
        if score > best.0 {
            best = (score, a);
        }
        a += 0.5;
    }
    // What a ray at any angle scores: the nebula's own edges and texture. An arm counts
    // when it stands far above that (and above the noise), not merely above zero.
    let mut all: Vec<f32> = (0..360).map(|i| mean(&profile(i as f32))).collect();
    let mid = all.len() / 2;
    let typical = *all.select_nth_unstable_by(mid, f32::total_cmp).1;
    let mut dev: Vec<f32> = all.iter().map(|x| (x - typical).abs()).collect();
    let spread = 1.4826 * *dev.select_nth_unstable_by(mid, f32::total_cmp).1;
    let mut arms = Vec::new();
    for m in 0..4 {
        let angle = best.1 + 90.0 * m as f32;
        let p = profile(angle);
        let score = mean(&p);
        log::debug!(
            "spike arm at {angle:.1}°: ridge {score:.4} (typical {typical:.4} ± {spread:.4})"
        );
        if score < 3.0 * sigma || score < typical + 8.0 * spread {
            continue;
        }
        // Its length: the last point where a 5-px running mean is still above the noise.
        let mut length = 0.0;
        for i in 0..p.len() {
            let lo = i.saturating_sub(2);
            let hi = (i + 3).min(p.len());
            if mean(&p[lo..hi]) > sigma {
                length = r0 + i as f32 + 3.0;
            }
        }
        if length > r0 {
            arms.push((angle, length));
        }
    }
    // A diffraction cross needs three of its four arms: two opposite arms alone are a
    // straight feature of the nebula through its centre (a jet, the Calabash's outflow),
    // which stays.
    if arms.len() < 3 {
        arms.clear();
    }
    arms
}

/// Interpolates across a strip of half-width `half` along one spike arm.
fn erase_spike(img: &mut Plane, centre: [f32; 2], deg: f32, r0: f32, r1: f32, half: f32) {
    let (s, c) = deg.to_radians().sin_cos();
    let (dx, dy) = (c, -s);
    let (nx, ny) = (-dy, dx);
    let copy = img.clone();
    let (w, h) = (img.width, img.height);
    let reach = r1 + half + 2.0;
    let c0 = (centre[0] - reach).floor().max(0.0) as usize;
    let c1 = ((centre[0] + reach).ceil() as usize).min(w.saturating_sub(1));
    let rr0 = (centre[1] - reach).floor().max(0.0) as usize;
    let rr1 = ((centre[1] + reach).ceil() as usize).min(h.saturating_sub(1));
    for row in rr0..=rr1 {
        for col in c0..=c1 {
            let (px, py) = (col as f32 + 0.5 - centre[0], row as f32 + 0.5 - centre[1]);
            let along = px * dx + py * dy;
            let across = px * nx + py * ny;
            if along < r0 || along > r1 || across.abs() > half {
                continue;
            }
            let edge = half + 1.5;
            let (bx, by) = (centre[0] + along * dx, centre[1] + along * dy);
            let a = copy.sample(bx + edge * nx, by + edge * ny);
            let b = copy.sample(bx - edge * nx, by - edge * ny);
            let t = (across + edge) / (2.0 * edge);
            img.set(col, row, [0, 1, 2].map(|ch| b[ch] + (a[ch] - b[ch]) * t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_ignores_a_single_bright_pixel() {
        let mut v = vec![0.1; 25];
        v[12] = 1.0;
        let m = median_filter(&v, 5, 5, 1);
        assert_eq!(m[12], 0.1);
    }
}
