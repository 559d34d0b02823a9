//! The deep-sky octree: which objects are near the camera (volume residency, SPEC §5), which
//! are in view (points and labels), and which one a click hits.
//!
//! Built like Celestia's DSO octree (reference §c): the root is centred at the origin with a
//! half-size of 1e11 ly, a node splits above 10 objects, and an object whose bounding sphere
//! straddles one of a node's three splitting planes stays in that node, so large objects sit
//! high in the tree and are never missed. Differences, all so that queries are exact:
//! - The tree is built top-down (not by insertion), so its shape does not depend on order.
//! - Each node keeps the bounding boxes of the centres and of the spheres in its subtree, and
//!   queries prune with those instead of the node cube (a sphere may poke out of its cube).
//! - Objects outside the root box, or with a non-finite centre or radius, are kept in a list
//!   that every query tests; Celestia's octree never visits them.
//! - Depth is capped at [`MAX_DEPTH`], so coincident points cannot recurse forever.
//! - Chains of empty nodes with a single child are collapsed, as in Celestia's static octree.
//! - No magnitude rule: callers filter by brightness themselves.
//!
//! A negative or NaN radius counts as 0 everywhere in this module.
//!
//! Neighbours: [`crate::catalog`] provides the objects (via
//! [`crate::catalog::DeepSkyObject::bounding_radius_ly`]); `crate::bench::octree` times it
//! against a linear scan.

use glam::{DVec3, DVec4};

use crate::catalog::Catalog;

/// Half the edge of the root cube, ly (`DSO_OCTREE_ROOT_SIZE`).
pub const ROOT_HALF_SIZE_LY: f64 = 1e11;
/// A node holding more objects than this splits (`DSOOctreeSplitThreshold`).
pub const SPLIT_THRESHOLD: usize = 10;
/// Nodes at this depth never split (half-size 1e11/2^40 ≈ 0.09 ly).
pub const MAX_DEPTH: u32 = 40;

/// What the octree indexes: a bounding sphere.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct OctreeItem {
    pub center_ly: DVec3,
    pub radius_ly: f64,
}

/// The radius the octree uses: negative and NaN count as 0.
fn effective_radius(r: f64) -> f64 {
    if r > 0.0 { r } else { 0.0 }
}

#[derive(Clone, Debug)]
struct Node {
    /// Bounding box of the centres in the subtree (for centre-distance queries).
    center_min: DVec3,
    center_max: DVec3,
    /// Bounding box of the spheres in the subtree (for frustum and ray queries).
    sphere_min: DVec3,
    sphere_max: DVec3,
    /// This node's own objects: `first..last` in the item arrays.
    first: u32,
    last: u32,
    /// The node after this subtree (pre-order), for skipping it.
    skip: u32,
}

/// A static octree over bounding spheres; indices refer to the slice it was built from.
#[derive(Clone, Debug, Default)]
pub struct Octree {
    nodes: Vec<Node>,
    /// Item data in node order (each node's objects are contiguous); the loose items follow
    /// the tree's, from `loose_start`.
    centers: Vec<DVec3>,
    radii: Vec<f64>,
    ids: Vec<u32>,
    loose_start: usize,
}

/// Bounds accumulated while building.
#[derive(Copy, Clone)]
struct Bounds {
    cmin: DVec3,
    cmax: DVec3,
    smin: DVec3,
    smax: DVec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        cmin: DVec3::INFINITY,
        cmax: DVec3::NEG_INFINITY,
        smin: DVec3::INFINITY,
        smax: DVec3::NEG_INFINITY,
    };

    fn add_sphere(&mut self, c: DVec3, r: f64) {
        self.cmin = self.cmin.min(c);
        self.cmax = self.cmax.max(c);
        self.smin = self.smin.min(c - r);
        self.smax = self.smax.max(c + r);
    }
}

struct Builder<'a> {
    items: &'a [OctreeItem],
    nodes: Vec<Node>,
    octants: Vec<u8>,
    scratch: Vec<u32>,
}

impl Builder<'_> {
    fn center(&self, id: u32) -> DVec3 {
        self.items[id as usize].center_ly
    }

    fn radius(&self, id: u32) -> f64 {
        effective_radius(self.items[id as usize].radius_ly)
    }

    fn bounds_of(&self, ids: &[u32]) -> Bounds {
        let mut b = Bounds::EMPTY;
        for &id in ids {
            b.add_sphere(self.center(id), self.radius(id));
        }
        b
    }

    /// Emits the subtree for `ids` (which sit at `base` in the final order). `ids` is
    /// reordered: this node's own objects first, then each child's.
    fn build(
        &mut self,
        ids: &mut [u32],
        base: usize,
        mut center: DVec3,
        mut half: f64,
        mut depth: u32,
    ) {
        // The subtree's bounds are those of all its objects, wherever they end up.
        let bounds = self.bounds_of(ids);
        loop {
            if ids.len() <= SPLIT_THRESHOLD || depth >= MAX_DEPTH {
                self.push_node(bounds, base, base + ids.len());
                return;
            }
            let child_half = half * 0.5;
            let child_center = |o: usize| {
                let s = |bit: usize| {
                    if o & bit != 0 {
                        child_half
                    } else {
                        -child_half
                    }
                };
                center + DVec3::new(s(1), s(2), s(4))
            };
            // Fast path for the long chains above the data (the root is 1e11 ly, the data
            // often 1e6): if every sphere lies on one side of each splitting plane, nothing
            // straddles and all objects go to one child, so this level collapses (below)
            // without looking at each object.
            let below = bounds.smax.cmplt(center);
            let above = bounds.smin.cmpge(center);
            if (below | above).all() {
                center = child_center(above.bitmask() as usize);
                half = child_half;
                depth += 1;
                continue;
            }
            // Objects whose sphere crosses a splitting plane stay here (Celestia's isStraddling).
            let mut own = 0;
            for i in 0..ids.len() {
                let id = ids[i];
                if (self.center(id) - center).abs().min_element() < self.radius(id) {
                    ids.swap(i, own);
                    own += 1;
                }
            }
            // Counting sort of the rest by octant: (x≥cx) | (y≥cy)<<1 | (z≥cz)<<2.
            let rest = &mut ids[own..];
            let mut counts = [0usize; 8];
            self.octants.clear();
            for &id in rest.iter() {
                let o = self.center(id).cmpge(center).bitmask() as usize;
                counts[o] += 1;
                self.octants.push(o as u8);
            }
            let mut next = [0usize; 8];
            for o in 1..8 {
                next[o] = next[o - 1] + counts[o - 1];
            }
            self.scratch.clear();
            self.scratch.resize(rest.len(), 0);
            for (k, &id) in rest.iter().enumerate() {
                let o = usize::from(self.octants[k]);
                self.scratch[next[o]] = id;
                next[o] += 1;
            }
            rest.copy_from_slice(&self.scratch);

            let nonempty = counts.iter().filter(|&&n| n > 0).count();
            if own == 0 && nonempty == 1 {
                // An empty node with one child is collapsed: descend without emitting it.
                let o = counts
                    .iter()
                    .position(|&n| n > 0)
                    .expect("one octant is non-empty");
                center = child_center(o);
                half = child_half;
                depth += 1;
                continue;
            }

            let node = self.push_node(bounds, base, base + own);
            let mut offset = own;
            for (o, &count) in counts.iter().enumerate() {
                if count > 0 {
                    self.build(
                        &mut ids[offset..offset + count],
                        base + offset,
                        child_center(o),
                        child_half,
                        depth + 1,
                    );
                    offset += count;
                }
            }
            self.nodes[node].skip = u32::try_from(self.nodes.len()).expect("fewer than 2^32 nodes");
            return;
        }
    }

    fn push_node(&mut self, b: Bounds, first: usize, last: usize) -> usize {
        let index = self.nodes.len();
        self.nodes.push(Node {
            center_min: b.cmin,
            center_max: b.cmax,
            sphere_min: b.smin,
            sphere_max: b.smax,
            first: u32::try_from(first).expect("fewer than 2^32 items"),
            last: u32::try_from(last).expect("fewer than 2^32 items"),
            skip: u32::try_from(index + 1).expect("fewer than 2^32 nodes"),
        });
        index
    }
}

/// Relative slack for pruning, far above f64 rounding, so that a box test never rejects what
/// the exact per-object test would accept.
const PRUNE_SLACK: f64 = 1e-10;

impl Octree {
    /// Builds the tree; the indices in query results are positions in `items`.
    pub fn build(items: &[OctreeItem]) -> Self {
        assert!(
            u32::try_from(items.len()).is_ok(),
            "an octree indexes fewer than 2^32 items"
        );
        let mut tree_ids = Vec::with_capacity(items.len());
        let mut loose_ids = Vec::new();
        for (i, it) in items.iter().enumerate() {
            let id = i as u32;
            let r = it.radius_ly;
            let inside = it.center_ly.abs().max_element() <= ROOT_HALF_SIZE_LY;
            if it.center_ly.is_finite() && (r.is_finite() || r.is_nan()) && inside {
                tree_ids.push(id);
            } else {
                loose_ids.push(id);
            }
        }
        let mut builder = Builder {
            items,
            nodes: Vec::new(),
            octants: Vec::new(),
            scratch: Vec::new(),
        };
        if !tree_ids.is_empty() {
            builder.build(&mut tree_ids, 0, DVec3::ZERO, ROOT_HALF_SIZE_LY, 0);
        }
        let loose_start = tree_ids.len();
        let ids: Vec<u32> = tree_ids.into_iter().chain(loose_ids).collect();
        let centers = ids.iter().map(|&i| items[i as usize].center_ly).collect();
        let radii = ids
            .iter()
            .map(|&i| effective_radius(items[i as usize].radius_ly))
            .collect();
        Octree {
            nodes: builder.nodes,
            centers,
            radii,
            ids,
            loose_start,
        }
    }

    /// Indexes every object of a catalog by its position and
    /// [`bounding_radius_ly`](crate::catalog::DeepSkyObject::bounding_radius_ly); indices are
    /// catalog indices.
    pub fn from_catalog(catalog: &Catalog) -> Self {
        let items: Vec<OctreeItem> = catalog
            .objects()
            .iter()
            .map(|o| OctreeItem {
                center_ly: o.position_ly,
                radius_ly: o.bounding_radius_ly(),
            })
            .collect();
        Self::build(&items)
    }

    /// Number of items indexed.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Number of tree nodes (for statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Items outside the root box or with a non-finite centre or radius (tested by every query).
    pub fn loose_count(&self) -> usize {
        self.ids.len() - self.loose_start
    }

    /// Visits the items of every node that `keep` accepts, then the loose items.
    fn for_each_candidate(
        &self,
        mut keep: impl FnMut(&Node) -> bool,
        mut visit: impl FnMut(usize),
    ) {
        let mut i = 0;
        while i < self.nodes.len() {
            let node = &self.nodes[i];
            if keep(node) {
                for k in node.first as usize..node.last as usize {
                    visit(k);
                }
                i += 1;
            } else {
                i = node.skip as usize;
            }
        }
        for k in self.loose_start..self.ids.len() {
            visit(k);
        }
    }

    /// Every item whose **centre** is within `distance_ly` of `point`:
    /// `center.distance_squared(point) <= distance_ly²` (the 250 ly residency rule). A negative
    /// or NaN distance selects nothing. `out` is cleared first; the order is unspecified.
    pub fn within_distance(&self, point: DVec3, distance_ly: f64, out: &mut Vec<u32>) {
        out.clear();
        if distance_ly.is_nan() || distance_ly < 0.0 {
            return;
        }
        let d2 = distance_ly * distance_ly;
        // Clamping is monotonic in f64, so the box distance never exceeds an inside centre's.
        let keep = |n: &Node| {
            let gap = (n.center_min - point)
                .max(point - n.center_max)
                .max(DVec3::ZERO);
            gap.length_squared() <= d2
        };
        self.for_each_candidate(keep, |k| {
            if self.centers[k].distance_squared(point) <= d2 {
                out.push(self.ids[k]);
            }
        });
    }

    /// Every item whose bounding sphere is not entirely outside any of the frustum's planes
    /// ([`Frustum::intersects_sphere`]). `out` is cleared first; the order is unspecified.
    pub fn in_frustum(&self, frustum: &Frustum, out: &mut Vec<u32>) {
        out.clear();
        let keep = |n: &Node| {
            frustum.planes.iter().all(|p| {
                let n3 = p.truncate();
                // The box corner furthest along the normal.
                let corner = DVec3::select(n3.cmpge(DVec3::ZERO), n.sphere_max, n.sphere_min);
                let slack = PRUNE_SLACK * (p.w.abs() + corner.abs().max_element());
                n3.dot(corner) + p.w >= -slack
            })
        };
        self.for_each_candidate(keep, |k| {
            if frustum.intersects_sphere(self.centers[k], self.radii[k]) {
                out.push(self.ids[k]);
            }
        });
    }

    /// The accepted item whose bounding sphere the ray hits first: the smallest entry distance
    /// `t ≥ 0` along the normalised `direction` ([`ray_sphere_entry`]; a ray starting inside a
    /// sphere hits it at 0). Ties, such as several spheres around the origin, go to the item
    /// whose centre is closest in angle to the ray (largest `v·d/|v|` with `v = centre − origin`,
    /// 1 when `v = 0`), then to the lower index. Returns the index and `t` in ly; None for a
    /// zero or non-finite direction or when nothing accepted is hit.
    pub fn pick(
        &self,
        origin: DVec3,
        direction: DVec3,
        accept: impl Fn(u32) -> bool,
    ) -> Option<(u32, f64)> {
        let dir = direction.normalize_or_zero();
        if dir == DVec3::ZERO || !origin.is_finite() {
            return None;
        }
        let mut best: Option<(f64, f64, u32)> = None; // (t, -cos, id)
        let mut i = 0;
        let visit = |k: usize, best: &mut Option<(f64, f64, u32)>| {
            let id = self.ids[k];
            let (c, r) = (self.centers[k], self.radii[k]);
            let Some(t) = ray_sphere_entry(origin, dir, c, r) else {
                return;
            };
            if best.is_some_and(|(bt, _, _)| t > bt) || !accept(id) {
                return;
            }
            let key = (t, -ray_cosine(origin, dir, c), id);
            if best.is_none_or(|b| key_less(key, b)) {
                *best = Some(key);
            }
        };
        while i < self.nodes.len() {
            let node = &self.nodes[i];
            let bound = best.map_or(f64::INFINITY, |(t, _, _)| t);
            match ray_box_entry(origin, dir, node.sphere_min, node.sphere_max) {
                Some(t) if t <= bound => {
                    for k in node.first as usize..node.last as usize {
                        visit(k, &mut best);
                    }
                    i += 1;
                }
                _ => i = node.skip as usize,
            }
        }
        for k in self.loose_start..self.ids.len() {
            visit(k, &mut best);
        }
        best.map(|(t, _, id)| (id, t))
    }
}

/// Lexicographic `(t, -cos, id)` comparison; NaN never wins.
fn key_less(a: (f64, f64, u32), b: (f64, f64, u32)) -> bool {
    a.0.total_cmp(&b.0)
        .then(a.1.total_cmp(&b.1))
        .then(a.2.cmp(&b.2))
        .is_lt()
}

/// The cosine of the angle between the unit ray direction and the direction to `center`
/// (1 when the centre is the origin): the tie-break of [`Octree::pick`].
pub fn ray_cosine(origin: DVec3, unit_dir: DVec3, center: DVec3) -> f64 {
    let v = center - origin;
    let len = v.length();
    if len > 0.0 {
        v.dot(unit_dir) / len
    } else {
        1.0
    }
}

/// Where a ray (unit `unit_dir`) enters a sphere: `Some(0)` if `origin` is inside or on it,
/// `Some(t)` for the first hit ahead, None if it misses or the sphere is behind. A negative or
/// NaN radius counts as 0. The perpendicular distance is computed from `v − (v·d)d` rather
/// than `|v|² − (v·d)²`, which would cancel for objects 1e10 ly away.
pub fn ray_sphere_entry(
    origin: DVec3,
    unit_dir: DVec3,
    center: DVec3,
    radius_ly: f64,
) -> Option<f64> {
    let r = effective_radius(radius_ly);
    let v = center - origin;
    let r2 = r * r;
    if v.length_squared() <= r2 {
        return Some(0.0);
    }
    let b = v.dot(unit_dir);
    if b.is_nan() || b < 0.0 {
        return None;
    }
    let perp2 = (v - unit_dir * b).length_squared();
    let h2 = r2 - perp2;
    if h2.is_nan() || h2 < 0.0 {
        return None;
    }
    Some((b - h2.sqrt()).max(0.0))
}

/// Entry distance of a ray into a box grown by [`PRUNE_SLACK`], or None if it misses.
fn ray_box_entry(origin: DVec3, dir: DVec3, lo: DVec3, hi: DVec3) -> Option<f64> {
    let slack =
        PRUNE_SLACK * lo.abs().max(hi.abs()).max(origin.abs()).max_element() + f64::MIN_POSITIVE;
    let (lo, hi) = (lo - slack, hi + slack);
    let mut t0 = 0.0_f64;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let (o, d) = (origin[a], dir[a]);
        if d.abs() < 1e-300 {
            if o < lo[a] || o > hi[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d;
        let (ta, tb) = ((lo[a] - o) * inv, (hi[a] - o) * inv);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

/// Celestia's infinite view frustum: 4 side planes and the near plane, with no far plane, in
/// f64 universe coordinates. A point `p` is inside a plane when `n·p + w ≥ 0` (`n` unit).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Frustum {
    /// Top, bottom, right, left, near.
    pub planes: [DVec4; 5],
}

impl Frustum {
    /// A perspective frustum at `eye_ly` looking along `forward`, `up` giving the roll;
    /// `fov_y_rad` is the full vertical angle (0 < fov < π), `aspect` width / height. If `up`
    /// is parallel to `forward`, some perpendicular is used. A zero `forward` looks along −z.
    pub fn new(
        eye_ly: DVec3,
        forward: DVec3,
        up: DVec3,
        fov_y_rad: f64,
        aspect: f64,
        near_ly: f64,
    ) -> Self {
        let f = forward.try_normalize().unwrap_or(DVec3::NEG_Z);
        let right = f
            .cross(up)
            .try_normalize()
            .unwrap_or_else(|| f.any_orthonormal_vector());
        let up = right.cross(f);
        let h = (fov_y_rad * 0.5).tan();
        let w = h * aspect;
        // Inside the top plane: (p−eye)·up ≤ h·(p−eye)·f, so the inward normal is h·f − up.
        let side = |n: DVec3| {
            let n = n.normalize();
            n.extend(-n.dot(eye_ly))
        };
        Frustum {
            planes: [
                side(f * h - up),
                side(f * h + up),
                side(f * w - right),
                side(f * w + right),
                f.extend(-f.dot(eye_ly) - near_ly),
            ],
        }
    }

    /// False only if the sphere lies entirely outside one plane (`n·c + w < −r`); like
    /// Celestia's test, a sphere near a corner outside two planes can still count as inside.
    pub fn intersects_sphere(&self, center_ly: DVec3, radius_ly: f64) -> bool {
        self.planes
            .iter()
            .all(|p| p.truncate().dot(center_ly) + p.w >= -radius_ly)
    }
}

/// A deterministic synthetic universe for benchmarks and tests: `count` spheres, 80 % in
/// Gaussian clusters and 20 % uniform in a cube of half-size 1e6 ly, radii log-uniform in
/// 10…3000 ly with one in a thousand of 1e5 ly (large objects that straddle splits).
pub fn synthetic_items(count: usize, seed: u64) -> Vec<OctreeItem> {
    const HALF: f64 = 1e6;
    let mut rng = SplitMix64(seed);
    let clusters: Vec<(DVec3, f64)> = (0..256)
        .map(|_| {
            (
                DVec3::new(rng.signed(), rng.signed(), rng.signed()) * HALF * 0.9,
                1e4 + 4e4 * rng.unit(),
            )
        })
        .collect();
    (0..count)
        .map(|_| {
            let center_ly = if rng.unit() < 0.8 {
                let (c, sigma) = clusters[(rng.next() % clusters.len() as u64) as usize];
                c + DVec3::new(rng.gauss(), rng.gauss(), rng.gauss()) * sigma
            } else {
                DVec3::new(rng.signed(), rng.signed(), rng.signed()) * HALF
            };
            let radius_ly = if rng.next().is_multiple_of(1000) {
                1e5
            } else {
                10.0 * 300f64.powf(rng.unit())
            };
            OctreeItem {
                center_ly,
                radius_ly,
            }
        })
        .collect()
}

/// Sebastiano Vigna's SplitMix64: tiny, fast, and good enough for synthetic data (the
/// deep-sky and the star octrees' benchmarks and tests).
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-1, 1).
    pub(crate) fn signed(&mut self) -> f64 {
        self.unit() * 2.0 - 1.0
    }

    /// Standard normal (Box–Muller).
    pub(crate) fn gauss(&mut self) -> f64 {
        let u = 1.0 - self.unit();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.unit()).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(x: f64, y: f64, z: f64, r: f64) -> OctreeItem {
        OctreeItem {
            center_ly: DVec3::new(x, y, z),
            radius_ly: r,
        }
    }

    fn sorted(mut v: Vec<u32>) -> Vec<u32> {
        v.sort_unstable();
        v
    }

    #[test]
    fn empty_tree() {
        let t = Octree::build(&[]);
        let mut out = vec![7];
        t.within_distance(DVec3::ZERO, 1e12, &mut out);
        assert!(out.is_empty());
        assert_eq!(t.pick(DVec3::ZERO, DVec3::X, |_| true), None);
    }

    #[test]
    fn distance_counts_centres_only() {
        let items = [
            item(10.0, 0.0, 0.0, 100.0),
            item(5.0, 0.0, 0.0, 0.0),
            item(0.0, 3.0, 4.0, 0.0),
        ];
        let t = Octree::build(&items);
        let mut out = Vec::new();
        t.within_distance(DVec3::ZERO, 5.0, &mut out);
        assert_eq!(
            sorted(out.clone()),
            vec![1, 2],
            "a big sphere whose centre is far does not count"
        );
        t.within_distance(DVec3::ZERO, -1.0, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn straddlers_stay_high_and_coincident_points_terminate() {
        let mut items: Vec<OctreeItem> = (0..1000).map(|_| item(1.0, 2.0, 3.0, 0.0)).collect();
        items.push(item(0.0, 0.0, 0.0, 5e4)); // straddles the root planes
        items.push(item(2e11, 0.0, 0.0, 1.0)); // outside the root
        items.push(item(f64::NAN, 0.0, 0.0, 1.0));
        let t = Octree::build(&items);
        assert_eq!(t.len(), items.len());
        assert_eq!(t.loose_count(), 2);
        let mut out = Vec::new();
        t.within_distance(DVec3::new(1.0, 2.0, 3.0), 0.0, &mut out);
        assert_eq!(out.len(), 1000);
        t.within_distance(DVec3::new(2e11, 0.0, 0.0), 1.0, &mut out);
        assert_eq!(out, vec![1001]);
    }

    #[test]
    fn ray_sphere_primitives() {
        // Hand-computed: a unit sphere at x = 5 is entered at t = 4.
        assert_eq!(
            ray_sphere_entry(DVec3::ZERO, DVec3::X, DVec3::new(5.0, 0.0, 0.0), 1.0),
            Some(4.0)
        );
        assert_eq!(
            ray_sphere_entry(DVec3::ZERO, DVec3::X, DVec3::new(-5.0, 0.0, 0.0), 1.0),
            None
        );
        assert_eq!(
            ray_sphere_entry(DVec3::ZERO, DVec3::X, DVec3::new(5.0, 1.5, 0.0), 1.0),
            None
        );
        assert_eq!(
            ray_sphere_entry(DVec3::ZERO, DVec3::X, DVec3::new(0.5, 0.0, 0.0), 1.0),
            Some(0.0)
        );
        // 3-4-5: a sphere of radius 5 at (4, 3, 0) seen along x from (−10, 0, 0): t = 14 − 4 = 10.
        let t = ray_sphere_entry(
            DVec3::new(-10.0, 0.0, 0.0),
            DVec3::X,
            DVec3::new(4.0, 3.0, 0.0),
            5.0,
        );
        assert!((t.expect("hit") - 10.0).abs() < 1e-12);
        // Far away: cancellation would lose a 1 ly sphere at 1e10 ly.
        let far = DVec3::new(1e10, 0.5, 0.0);
        let t = ray_sphere_entry(DVec3::ZERO, DVec3::X, far, 1.0).expect("hit");
        assert!((t - (1e10 - 0.75f64.sqrt())).abs() < 1e-4, "{t}");
    }

    #[test]
    fn pick_prefers_nearest_and_then_the_centre_closest_to_the_ray() {
        let items = [
            item(10.0, 0.0, 0.0, 1.0),
            item(20.0, 0.0, 0.0, 5.0),
            item(0.0, 0.5, 0.0, 2.0),
            item(1.0, 0.0, 0.0, 2.0),
        ];
        let t = Octree::build(&items);
        // Inside items 2 and 3: item 3's centre lies on the ray.
        assert_eq!(t.pick(DVec3::ZERO, DVec3::X, |_| true), Some((3, 0.0)));
        assert_eq!(t.pick(DVec3::ZERO, DVec3::X, |i| i < 2), Some((0, 9.0)));
        assert_eq!(t.pick(DVec3::ZERO, DVec3::X, |i| i == 1), Some((1, 15.0)));
        assert_eq!(t.pick(DVec3::ZERO, DVec3::ZERO, |_| true), None);
    }

    #[test]
    fn frustum_planes() {
        let f = Frustum::new(
            DVec3::new(0.0, 0.0, 10.0),
            DVec3::NEG_Z,
            DVec3::Y,
            90f64.to_radians(),
            1.0,
            0.1,
        );
        for p in f.planes {
            assert!((p.truncate().length() - 1.0).abs() < 1e-12);
        }
        assert!(f.intersects_sphere(DVec3::ZERO, 0.0));
        // 45° half-angle: at depth 10 the edge is at y = 10.
        assert!(f.intersects_sphere(DVec3::new(0.0, 9.9, 0.0), 0.0));
        assert!(!f.intersects_sphere(DVec3::new(0.0, 10.1, 0.0), 0.0));
        assert!(f.intersects_sphere(DVec3::new(0.0, 10.1, 0.0), 0.1));
        assert!(
            !f.intersects_sphere(DVec3::new(0.0, 0.0, 20.0), 1.0),
            "behind the eye"
        );
        assert!(
            !f.intersects_sphere(DVec3::new(0.0, 0.0, 9.95), 0.0),
            "in front of the near plane"
        );
        // Degenerate up vector still gives unit planes.
        let g = Frustum::new(DVec3::ZERO, DVec3::Y, DVec3::Y, 1.0, 1.0, 0.0);
        assert!(g.intersects_sphere(DVec3::new(0.0, 5.0, 0.0), 0.0));
    }

    #[test]
    fn synthetic_is_deterministic() {
        assert_eq!(synthetic_items(100, 7), synthetic_items(100, 7));
        assert_ne!(synthetic_items(100, 7), synthetic_items(100, 8));
    }
}
