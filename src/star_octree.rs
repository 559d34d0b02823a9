//! The star octree: which stars are brighter than an apparent-magnitude limit seen from a
//! point, optionally inside a view frustum — the query a sky of 10⁵–10⁶ stars makes every
//! frame.
//!
//! As in Celestia's star octree (`stardbbuilder.cpp`, `StarOctreeTraits`), every cell knows
//! the absolute magnitude of the brightest star below it, so a cell whose brightest star,
//! placed at the cell's nearest point to the observer, would still be fainter than the
//! limit is skipped with everything in it. The differences, all so that a query returns
//! exactly what testing every star would ([`scan`]):
//! - The tree is built top-down over the stars' own bounding box, not a fixed 10⁷ ly root,
//!   so stars 2·10⁹ ly away and coincident stars are handled alike (depth is capped at
//!   [`MAX_DEPTH`]). Stars sit in leaves of at most [`LEAF_SIZE`], sorted by absolute
//!   magnitude, so a leaf scan stops at the first star too faint to pass.
//! - Cells are pruned with the tight box of their stars, in `f64`; a star is tested with
//!   the same expression as the scan (SPEC §1.3's `m = M + 5·log10(d / 32.6156)` ≤ limit,
//!   and [`Frustum::intersects_sphere`] with radius 0).
//! - A star at the observer's position has distance 0 and `m = −∞`: it passes the
//!   magnitude test (it is as bright as can be) without NaN; the frustum's near plane
//!   decides whether it is in view. Stars with a non-finite position or magnitude are kept
//!   aside and tested on every query.
//!
//! Neighbours: [`crate::catalog::stars`] provides the stars; [`crate::octree`] is the
//! deep-sky octree, whose [`Frustum`] this one shares; `crate::bench::stars` times it.

use glam::DVec3;

use crate::catalog::stars::{Star, app_mag};
use crate::octree::{Frustum, SplitMix64};

/// Stars per leaf.
pub const LEAF_SIZE: usize = 32;
/// Cells at this depth never split.
pub const MAX_DEPTH: u32 = 40;
/// Magnitude slack when pruning, so that rounding in a cell's distance never drops a star
/// that the exact per-star test would keep.
const PRUNE_SLACK_MAG: f64 = 1e-9;

#[derive(Clone, Debug)]
struct Node {
    bmin: DVec3,
    bmax: DVec3,
    /// Smallest absolute magnitude in the subtree.
    brightest: f64,
    /// This node's stars (leaves only): `first..last` in the item arrays.
    first: u32,
    last: u32,
    /// The node after this subtree (pre-order).
    skip: u32,
}

/// A static octree over star positions and absolute magnitudes; query results are indices
/// into the slice it was built from.
#[derive(Clone, Debug, Default)]
pub struct StarOctree {
    nodes: Vec<Node>,
    positions: Vec<DVec3>,
    abs_mags: Vec<f64>,
    ids: Vec<u32>,
    /// Items from here on are the non-finite ones, tested on every query.
    loose_start: usize,
}

/// What a query asks for.
#[derive(Copy, Clone, Debug)]
pub struct StarQuery<'f> {
    pub observer_ly: DVec3,
    /// Stars with apparent magnitude ≤ this pass.
    pub limit_app_mag: f64,
    pub frustum: Option<&'f Frustum>,
}

impl StarQuery<'_> {
    /// The per-star test, shared by the octree and [`scan`].
    #[inline]
    pub fn passes(&self, pos_ly: DVec3, abs_mag: f64) -> bool {
        app_mag(abs_mag, pos_ly.distance(self.observer_ly)) <= self.limit_app_mag
            && self
                .frustum
                .is_none_or(|f| f.intersects_sphere(pos_ly, 0.0))
    }
}

impl StarOctree {
    /// The octree of `stars` (barycenters included: they have magnitude 30 and so pass
    /// no ordinary limit).
    pub fn build(stars: &[Star]) -> Self {
        let items: Vec<(DVec3, f64)> = stars
            .iter()
            .map(|s| (s.pos_ly, f64::from(s.abs_mag)))
            .collect();
        Self::from_points(&items)
    }

    /// The octree of `(position, absolute magnitude)` points.
    pub fn from_points(items: &[(DVec3, f64)]) -> Self {
        let n = u32::try_from(items.len()).expect("fewer than 2^32 stars");
        let (mut finite, loose): (Vec<u32>, Vec<u32>) = (0..n).partition(|&i| {
            let (p, m) = items[i as usize];
            p.is_finite() && m.is_finite()
        });
        let mut tree = StarOctree {
            nodes: Vec::new(),
            positions: Vec::with_capacity(items.len()),
            abs_mags: Vec::with_capacity(items.len()),
            ids: Vec::with_capacity(items.len()),
            loose_start: 0,
        };
        if !finite.is_empty() {
            tree.build_node(items, &mut finite, 0);
        }
        tree.loose_start = tree.ids.len();
        for i in loose {
            tree.push_item(items, i);
        }
        tree
    }

    fn push_item(&mut self, items: &[(DVec3, f64)], i: u32) {
        let (p, m) = items[i as usize];
        self.positions.push(p);
        self.abs_mags.push(m);
        self.ids.push(i);
    }

    fn build_node(&mut self, items: &[(DVec3, f64)], ids: &mut [u32], depth: u32) {
        let mut bmin = DVec3::splat(f64::INFINITY);
        let mut bmax = DVec3::splat(f64::NEG_INFINITY);
        let mut brightest = f64::INFINITY;
        for &i in ids.iter() {
            let (p, m) = items[i as usize];
            bmin = bmin.min(p);
            bmax = bmax.max(p);
            brightest = brightest.min(m);
        }
        let me = self.nodes.len();
        self.nodes.push(Node {
            bmin,
            bmax,
            brightest,
            first: 0,
            last: 0,
            skip: 0,
        });
        let center = (bmin + bmax) * 0.5;
        let splittable = ids.len() > LEAF_SIZE && depth < MAX_DEPTH && bmax != bmin;
        if splittable {
            let octant = |i: &u32| {
                let p = items[*i as usize].0;
                u8::from(p.x >= center.x)
                    | (u8::from(p.y >= center.y) << 1)
                    | (u8::from(p.z >= center.z) << 2)
            };
            ids.sort_unstable_by_key(octant);
            let mut start = 0;
            while start < ids.len() {
                let o = octant(&ids[start]);
                let len = ids[start..].iter().take_while(|i| octant(i) == o).count();
                self.build_node(items, &mut ids[start..start + len], depth + 1);
                start += len;
            }
        } else {
            ids.sort_unstable_by(|a, b| items[*a as usize].1.total_cmp(&items[*b as usize].1));
            let first = u32::try_from(self.ids.len()).expect("fewer than 2^32 stars");
            for &i in ids.iter() {
                self.push_item(items, i);
            }
            self.nodes[me].first = first;
            self.nodes[me].last = first + ids.len() as u32;
        }
        self.nodes[me].skip = u32::try_from(self.nodes.len()).expect("fewer than 2^32 nodes");
    }

    /// Stars indexed.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Appends to `out` (cleared first) the index of every star that passes `q`, in tree
    /// order.
    pub fn query(&self, q: &StarQuery<'_>, out: &mut Vec<u32>) {
        out.clear();
        let mut i = 0usize;
        while i < self.nodes.len() {
            let n = &self.nodes[i];
            let gap = (n.bmin - q.observer_ly)
                .max(q.observer_ly - n.bmax)
                .max(DVec3::ZERO);
            let d_min = gap.length();
            let faint = app_mag(n.brightest, d_min) > q.limit_app_mag + PRUNE_SLACK_MAG;
            if faint || q.frustum.is_some_and(|f| box_outside(f, n.bmin, n.bmax)) {
                i = n.skip as usize;
                continue;
            }
            if n.first < n.last {
                // Sorted by magnitude: past this one, no star can pass from d_min or farther.
                let faintest_useful = q.limit_app_mag + PRUNE_SLACK_MAG
                    - 5.0 * (d_min / crate::catalog::stars::TEN_PARSECS_LY).log10();
                for k in n.first as usize..n.last as usize {
                    if self.abs_mags[k] > faintest_useful {
                        break;
                    }
                    if q.passes(self.positions[k], self.abs_mags[k]) {
                        out.push(self.ids[k]);
                    }
                }
            }
            i += 1;
        }
        for k in self.loose_start..self.ids.len() {
            if q.passes(self.positions[k], self.abs_mags[k]) {
                out.push(self.ids[k]);
            }
        }
    }
}

/// Whether the box lies entirely outside one plane: its corner furthest along the plane's
/// inward normal is outside. A star in the box is never further along any normal than that
/// corner, in floating point too (each product and sum is monotonic), so no star the exact
/// test keeps is in a box this rejects.
fn box_outside(f: &Frustum, bmin: DVec3, bmax: DVec3) -> bool {
    f.planes.iter().any(|p| {
        let n = p.truncate();
        let far = DVec3::new(
            if n.x >= 0.0 { bmax.x } else { bmin.x },
            if n.y >= 0.0 { bmax.y } else { bmin.y },
            if n.z >= 0.0 { bmax.z } else { bmin.z },
        );
        n.dot(far) + p.w < 0.0
    })
}

/// The linear scan the octree must match and beat: every star tested with
/// [`StarQuery::passes`], indices in order.
pub fn scan(items: &[(DVec3, f64)], q: &StarQuery<'_>, out: &mut Vec<u32>) {
    out.clear();
    for (i, (p, m)) in items.iter().enumerate() {
        if q.passes(*p, *m) {
            out.push(i as u32);
        }
    }
}

/// A deterministic synthetic sky for tests and benchmarks: `count` stars, 90 % in a disc
/// of radius 50,000 ly and scale height 1,000 ly around the origin, 10 % in clusters, with
/// absolute magnitudes from −8 to 16 weighted towards faint dwarfs as real stars are.
pub fn synthetic_stars(count: usize, seed: u64) -> Vec<(DVec3, f64)> {
    let mut rng = SplitMix64(seed);
    let clusters: Vec<DVec3> = (0..64)
        .map(|_| DVec3::new(rng.signed() * 3e4, rng.signed() * 5e2, rng.signed() * 3e4))
        .collect();
    (0..count)
        .map(|_| {
            let pos = if rng.unit() < 0.9 {
                let r = 5e4 * rng.unit().sqrt();
                let a = rng.unit() * std::f64::consts::TAU;
                DVec3::new(r * a.cos(), 1e3 * rng.signed() * rng.unit(), r * a.sin())
            } else {
                let c = clusters[(rng.next() % 64) as usize];
                c + DVec3::new(rng.signed(), rng.signed(), rng.signed()) * 30.0
            };
            // Faint stars are the many: M = 16 − 24·u², u uniform.
            let u = rng.unit();
            (pos, 16.0 - 24.0 * u * u)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(items: &[(DVec3, f64)], q: &StarQuery<'_>) -> usize {
        let tree = StarOctree::from_points(items);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        tree.query(q, &mut a);
        scan(items, q, &mut b);
        a.sort_unstable();
        assert_eq!(a, b, "observer {} limit {}", q.observer_ly, q.limit_app_mag);
        b.len()
    }

    #[test]
    fn matches_the_scan_on_random_skies() {
        let items = synthetic_stars(20_000, 7);
        let mut rng = SplitMix64(99);
        let mut total = 0;
        for k in 0..40 {
            let observer = DVec3::new(rng.signed(), rng.signed() * 0.02, rng.signed()) * 5e4;
            let frustum = Frustum::new(
                observer,
                DVec3::new(rng.signed(), rng.signed(), rng.signed()),
                DVec3::Y,
                (10.0 + 100.0 * rng.unit()).to_radians(),
                1.5,
                1e-3,
            );
            let q = StarQuery {
                observer_ly: observer,
                limit_app_mag: 2.0 + 12.0 * rng.unit(),
                frustum: (k % 2 == 0).then_some(&frustum),
            };
            total += check(&items, &q);
        }
        assert!(total > 100, "the queries select something: {total}");
    }

    #[test]
    fn observer_inside_a_cell_and_on_a_star() {
        let items = synthetic_stars(5_000, 3);
        // In the middle of the disc: inside many cells.
        let q = StarQuery {
            observer_ly: DVec3::new(10.0, 0.0, -20.0),
            limit_app_mag: 6.5,
            frustum: None,
        };
        check(&items, &q);
        // Exactly at a star: distance 0 gives −∞, which passes; no NaN anywhere.
        let at = items[123].0;
        let q = StarQuery {
            observer_ly: at,
            limit_app_mag: -20.0,
            frustum: None,
        };
        let tree = StarOctree::from_points(&items);
        let mut out = Vec::new();
        tree.query(&q, &mut out);
        assert!(out.contains(&123), "{out:?}");
        check(&items, &q);
        // With a frustum the near plane leaves the star at the eye out.
        let f = Frustum::new(at, DVec3::X, DVec3::Y, 1.0, 1.0, 1e-6);
        let q = StarQuery {
            frustum: Some(&f),
            ..q
        };
        tree.query(&q, &mut out);
        assert!(!out.contains(&123));
        check(&items, &q);
    }

    #[test]
    fn far_coincident_and_non_finite_stars() {
        let mut items: Vec<(DVec3, f64)> = (0..300)
            .map(|i| {
                (
                    DVec3::new(2e9, -1e9, 5e8) + DVec3::splat(f64::from(i) * 1e-3),
                    -10.0,
                )
            })
            .collect();
        items.extend((0..100).map(|_| (DVec3::new(1.0, 2.0, 3.0), 5.0)));
        items.push((DVec3::new(f64::NAN, 0.0, 0.0), 1.0));
        items.push((DVec3::ZERO, f64::NEG_INFINITY));
        // −10 at 2.29e9 ly is magnitude 29.23; 5 at 3.74 ly is magnitude 0.30.
        for limit in [0.2, 0.4, 29.2, 29.3, 40.0] {
            let q = StarQuery {
                observer_ly: DVec3::ZERO,
                limit_app_mag: limit,
                frustum: None,
            };
            check(&items, &q);
        }
        let q = StarQuery {
            observer_ly: DVec3::new(2e9, -1e9, 5e8),
            limit_app_mag: 0.0,
            frustum: None,
        };
        assert_eq!(
            check(&items, &q),
            301,
            "the far group seen from inside it, and the −∞ star"
        );
    }
}
