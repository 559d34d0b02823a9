//! Seeded 3-D gradient noise and its fractal sums, written by hand so that a volume is a
//! pure function of (preset, size): no global RNG, no tables built at run time, nothing
//! that depends on which thread evaluates which voxel.
//!
//! [`Noise::gradient`] is Perlin's improved noise (quintic fade, twelve edge gradients)
//! with the permutation table replaced by an integer hash of the lattice point and the
//! seed, so every seed is a different, infinite, non-repeating field.

use glam::Vec3;

/// A noise field; `seed` selects an independent field, octaves derive their own seeds.
#[derive(Copy, Clone, Debug)]
pub struct Noise {
    seed: u32,
}

impl Noise {
    pub const fn new(seed: u32) -> Self {
        Self { seed }
    }

    /// Fractional Brownian motion: `octaves` of gradient noise, each at twice the
    /// frequency and half the amplitude of the last, normalised back into about [-1, 1].
    pub fn fbm(self, p: Vec3, octaves: u32) -> f32 {
        let mut sum = 0.0;
        let mut amplitude = 1.0;
        let mut norm = 0.0;
        let mut q = p;
        for octave in 0..octaves {
            sum += amplitude * gradient(octave_seed(self.seed, octave), q);
            norm += amplitude;
            amplitude *= 0.5;
            // 2.03 rather than 2 so that the octaves' lattices never line up.
            q *= 2.03;
        }
        sum / norm
    }

    /// Ridged fBm in [0, 1]: `1 − |noise|` squared peaks in thin sheets and threads where
    /// the noise crosses zero, which reads as filaments in projection.
    pub fn ridged(self, p: Vec3, octaves: u32) -> f32 {
        let mut sum = 0.0;
        let mut amplitude = 1.0;
        let mut norm = 0.0;
        let mut q = p;
        for octave in 0..octaves {
            let r = 1.0 - gradient(octave_seed(self.seed, octave), q).abs().min(1.0);
            sum += amplitude * r * r;
            norm += amplitude;
            amplitude *= 0.5;
            q *= 2.03;
        }
        sum / norm
    }
}

/// A uniform value in [0, 1) for the integer `n`: per-feature jitter (rung heights, ray
/// angles) that stays the same at every size.
pub fn hash01(seed: u32, n: i32) -> f32 {
    (hash(seed, n, 0x5EED, -7) >> 8) as f32 / (1u32 << 24) as f32
}

fn octave_seed(seed: u32, octave: u32) -> u32 {
    seed.wrapping_add(octave.wrapping_mul(0x9E37_79B9))
}

/// Hash of a lattice point: distinct odd multipliers per axis, then murmur3's finaliser so
/// that neighbouring points get unrelated bits.
fn hash(seed: u32, x: i32, y: i32, z: i32) -> u32 {
    let mut h = seed
        ^ (x as u32).wrapping_mul(0x8DA6_B343)
        ^ (y as u32).wrapping_mul(0xD816_3841)
        ^ (z as u32).wrapping_mul(0xCB1A_B31F);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 13;
    h = h.wrapping_mul(0xC2B2_AE35);
    h ^= h >> 16;
    h
}

/// Dot product of one of Perlin's twelve cube-edge gradients (four repeated to make
/// sixteen) with the offset `(x, y, z)`.
fn grad(h: u32, x: f32, y: f32, z: f32) -> f32 {
    match h >> 28 {
        0 | 12 => x + y,
        1 | 13 => -x + y,
        2 => x - y,
        3 => -x - y,
        4 => x + z,
        5 => -x + z,
        6 => x - z,
        7 => -x - z,
        8 => y + z,
        9 | 14 => -y + z,
        10 => y - z,
        _ => -y - z,
    }
}

fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

/// Gradient noise in about [-1, 1], zero on every integer lattice point.
fn gradient(seed: u32, p: Vec3) -> f32 {
    let cell = p.floor();
    let (x0, y0, z0) = (cell.x as i32, cell.y as i32, cell.z as i32);
    let f = p - cell;
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let g = |dx: i32, dy: i32, dz: i32| {
        grad(
            hash(seed, x0 + dx, y0 + dy, z0 + dz),
            f.x - dx as f32,
            f.y - dy as f32,
            f.z - dz as f32,
        )
    };
    let x00 = lerp(g(0, 0, 0), g(1, 0, 0), u);
    let x10 = lerp(g(0, 1, 0), g(1, 1, 0), u);
    let x01 = lerp(g(0, 0, 1), g(1, 0, 1), u);
    let x11 = lerp(g(0, 1, 1), g(1, 1, 1), u);
    // Perlin's 3-D noise peaks near ±1 only in rare corners; the factor brings its
    // typical excursions closer to the nominal range without ever exceeding ~1.1.
    0.97 * lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_on_lattice_and_bounded() {
        let n = Noise::new(7);
        assert_eq!(gradient(7, Vec3::new(3.0, -2.0, 5.0)), 0.0);
        let mut lo = f32::MAX;
        let mut hi = f32::MIN;
        for i in 0..20_000 {
            let t = i as f32;
            let p = Vec3::new(t * 0.137, t * 0.0731 - 40.0, t * 0.291 + 3.3);
            let v = n.fbm(p, 5);
            lo = lo.min(v);
            hi = hi.max(v);
            let r = n.ridged(p, 3);
            assert!((0.0..=1.0).contains(&r), "ridged {r}");
        }
        assert!(lo > -1.2 && hi < 1.2, "fbm range {lo}..{hi}");
        // Not degenerate: it really varies.
        assert!(hi - lo > 0.8, "fbm range {lo}..{hi}");
    }

    #[test]
    fn seeds_give_different_fields() {
        let p = Vec3::new(0.3, 1.7, -2.2);
        assert_ne!(Noise::new(1).fbm(p, 4), Noise::new(2).fbm(p, 4));
        assert_eq!(Noise::new(1).fbm(p, 4), Noise::new(1).fbm(p, 4));
    }
}
