//! The octree against brute force: for random scenes (large objects straddling splits,
//! coincident points, objects at ±1e10 ly and outside the root, negative and NaN radii) and
//! for the real catalogs, every query returns exactly what testing every object would.
//!
//! The per-object predicates (`Frustum::intersects_sphere`, `ray_sphere_entry`,
//! `ray_cosine`) are shared with the brute force on purpose: this file tests the tree's
//! pruning and bookkeeping; the predicates have hand-computed unit tests in `src/octree.rs`.

use std::path::Path;

use glam::DVec3;
use nebulon::catalog::{Catalog, ObjectType};
use nebulon::octree::{Frustum, Octree, OctreeItem, ray_cosine, ray_sphere_entry};

/// xorshift64*, deterministic.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }

    fn vec(&mut self, half: f64) -> DVec3 {
        DVec3::new(
            self.range(-half, half),
            self.range(-half, half),
            self.range(-half, half),
        )
    }

    fn dir(&mut self) -> DVec3 {
        loop {
            let v = self.vec(1.0);
            if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                return v;
            }
        }
    }

    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[(self.next() % xs.len() as u64) as usize]
    }
}

fn brute_distance(items: &[OctreeItem], p: DVec3, d: f64) -> Vec<u32> {
    if d.is_nan() || d < 0.0 {
        return Vec::new();
    }
    (0..items.len() as u32)
        .filter(|&i| (items[i as usize].center_ly - p).length_squared() <= d * d)
        .collect()
}

fn brute_frustum(items: &[OctreeItem], f: &Frustum) -> Vec<u32> {
    // The octree documents that a negative or NaN radius counts as 0.
    (0..items.len() as u32)
        .filter(|&i| {
            f.intersects_sphere(
                items[i as usize].center_ly,
                items[i as usize].radius_ly.max(0.0),
            )
        })
        .collect()
}

fn brute_pick(
    items: &[OctreeItem],
    o: DVec3,
    dir: DVec3,
    accept: impl Fn(u32) -> bool,
) -> Option<(u32, f64)> {
    let d = dir.normalize_or_zero();
    if d == DVec3::ZERO {
        return None;
    }
    let mut best: Option<(f64, f64, u32)> = None;
    for (i, it) in items.iter().enumerate() {
        let i = i as u32;
        if !accept(i) {
            continue;
        }
        let Some(t) = ray_sphere_entry(o, d, it.center_ly, it.radius_ly) else {
            continue;
        };
        let key = (t, -ray_cosine(o, d, it.center_ly), i);
        let better = match best {
            None => true,
            Some(b) => key
                .0
                .total_cmp(&b.0)
                .then(key.1.total_cmp(&b.1))
                .then(key.2.cmp(&b.2))
                .is_lt(),
        };
        if better {
            best = Some(key);
        }
    }
    best.map(|(t, _, i)| (i, t))
}

fn sorted(mut v: Vec<u32>) -> Vec<u32> {
    v.sort_unstable();
    v
}

/// A random scene of one of several shapes.
fn scene(rng: &mut Rng, shape: usize, n: usize) -> Vec<OctreeItem> {
    let mut items = Vec::with_capacity(n);
    for k in 0..n {
        let (center_ly, radius_ly) = match shape {
            // Uniform in a small cube, small radii: a deep tree.
            0 => (rng.vec(1e3), rng.log_range(0.01, 10.0)),
            // Clusters of coincident points, plus a few huge spheres straddling everything.
            1 => {
                if k % 50 == 0 {
                    (rng.vec(1e4), rng.range(1e3, 2e4))
                } else {
                    let c = (k / 100) as f64;
                    (DVec3::new(c * 37.0, -c, c * 0.5), 0.0)
                }
            }
            // Spread over ±1e10 ly with a huge range of radii, and some outside the root.
            2 => {
                let r = rng.log_range(1e-3, 1e9);
                match k % 20 {
                    0 => (rng.vec(3e11), r),
                    1 => (DVec3::splat(1e10) * rng.pick(&[1.0, -1.0]), r),
                    _ => (rng.vec(1e10), r),
                }
            }
            // Like the real sky: everything within ±1e6 ly, some radii larger than the spacing.
            3 => (rng.vec(1e6) * rng.unit().powi(3), rng.log_range(1.0, 3e5)),
            // Hostile values: negative, NaN and infinite radii, NaN centres, points on the
            // root's splitting planes.
            _ => {
                let c = match k % 7 {
                    0 => DVec3::new(0.0, rng.range(-10.0, 10.0), 0.0),
                    1 => DVec3::new(f64::NAN, 1.0, 2.0),
                    2 => DVec3::new(1e11, -1e11, 0.0),
                    _ => rng.vec(100.0),
                };
                let r = match k % 5 {
                    0 => -3.0,
                    1 => f64::NAN,
                    2 if k % 3 == 0 => f64::INFINITY,
                    _ => rng.log_range(0.1, 50.0),
                };
                (c, r)
            }
        };
        items.push(OctreeItem {
            center_ly,
            radius_ly,
        });
    }
    items
}

/// Counts of non-empty results, so that the comparison is known not to be vacuous.
#[derive(Default, Debug)]
struct Hits {
    distance: usize,
    frustum: usize,
    frustum_partial: usize,
    pick: usize,
}

fn check_scene(items: &[OctreeItem], rng: &mut Rng, queries: usize, what: &str, hits: &mut Hits) {
    let tree = Octree::build(items);
    assert_eq!(tree.len(), items.len());
    let scale = items
        .iter()
        .map(|i| i.center_ly.abs().max_element())
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max);
    let mut out = Vec::new();
    for q in 0..queries {
        // Query points near objects most of the time, so that results are not empty.
        let base = items[(rng.next() % items.len() as u64) as usize].center_ly;
        let base = if base.is_finite() { base } else { DVec3::ZERO };
        let spread = scale * rng.pick(&[0.0, 1e-3, 0.1, 1.0]);
        let p = base + rng.vec(spread);
        let d = scale * rng.pick(&[0.0, 1e-4, 1e-2, 0.3, 3.0]) * rng.unit();
        tree.within_distance(p, d, &mut out);
        assert_eq!(
            sorted(out.clone()),
            brute_distance(items, p, d),
            "{what} #{q}: within {d} of {p}"
        );
        hits.distance += usize::from(!out.is_empty());

        let spread = scale * rng.pick(&[1e-3, 0.1, 1.0]);
        let eye = base + rng.vec(spread);
        let fov = rng.range(0.5f64.to_radians(), 150f64.to_radians());
        let frustum = Frustum::new(
            eye,
            rng.dir(),
            rng.dir(),
            fov,
            rng.range(0.3, 3.0),
            rng.pick(&[0.0, 1e-3, 1.0]) * scale * 1e-3,
        );
        tree.in_frustum(&frustum, &mut out);
        assert_eq!(
            sorted(out.clone()),
            brute_frustum(items, &frustum),
            "{what} #{q}: {frustum:?}"
        );
        hits.frustum += usize::from(!out.is_empty());
        hits.frustum_partial += usize::from(!out.is_empty() && out.len() < items.len());

        // Rays towards an object (often a hit) or anywhere.
        let target = items[(rng.next() % items.len() as u64) as usize].center_ly;
        let dir = if target.is_finite() && q % 2 == 0 {
            target - eye + rng.vec(scale * 1e-3)
        } else {
            rng.dir()
        };
        let modulus = 1 + q as u32 % 4;
        let accept = |i: u32| i % modulus != 1;
        let picked = tree.pick(eye, dir, accept);
        assert_eq!(
            picked,
            brute_pick(items, eye, dir, accept),
            "{what} #{q}: ray from {eye} along {dir}"
        );
        hits.pick += usize::from(picked.is_some());
    }
}

/// `NEBULON_SOAK=N` runs N times as many scenes (with another seed).
#[test]
fn random_scenes_match_brute_force() {
    let soak: usize = std::env::var("NEBULON_SOAK")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut rng = Rng(0x0c7_7ee5_eed5 ^ (soak as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut hits = Hits::default();
    for round in 0..40 * soak {
        let shape = round % 5;
        let n = [1, 9, 11, 200, 3000][(round / 5) % 5] + (round * 13) % 200;
        let items = scene(&mut rng, shape, n);
        check_scene(
            &items,
            &mut rng,
            60,
            &format!("round {round} shape {shape} n {n}"),
            &mut hits,
        );
    }
    // 2400 queries of each kind; a good share must select something (and not everything).
    let q = 60 * 40 * soak;
    assert!(
        hits.distance > q / 4 && hits.frustum_partial > q / 4 && hits.pick > q / 4,
        "{hits:?}"
    );
}

#[test]
fn inside_many_spheres_the_ray_picks_the_centre_closest_to_it() {
    // Nested spheres around the origin: all are hit at t = 0.
    let items: Vec<OctreeItem> = (1..=30)
        .map(|k| OctreeItem {
            center_ly: DVec3::new(k as f64, (k % 7) as f64 - 3.0, 0.0) * 10.0,
            radius_ly: 1e3,
        })
        .collect();
    let tree = Octree::build(&items);
    let got = tree
        .pick(DVec3::ZERO, DVec3::X, |_| true)
        .expect("inside all");
    assert_eq!(got.1, 0.0);
    // Closest in angle to +x: the centres with y = 0, i.e. k % 7 == 3; the lowest index wins ties.
    assert_eq!(got.0, 2, "{got:?}");
    assert_eq!(
        got,
        brute_pick(&items, DVec3::ZERO, DVec3::X, |_| true).expect("same")
    );
}

#[test]
fn far_away_objects_keep_their_precision() {
    // A 1 ly sphere 1e10 ly away is still picked, found and culled exactly.
    let far = DVec3::new(1e10, -1e10, 5e9);
    let items = vec![
        OctreeItem {
            center_ly: far,
            radius_ly: 1.0,
        },
        OctreeItem {
            center_ly: far + DVec3::new(3.0, 0.0, 0.0),
            radius_ly: 1.0,
        },
    ];
    let tree = Octree::build(&items);
    let eye = far - DVec3::new(100.0, 0.0, 0.0);
    assert_eq!(tree.pick(eye, DVec3::X, |_| true), Some((0, 99.0)));
    let mut out = Vec::new();
    tree.within_distance(far + DVec3::new(2.0, 0.0, 0.0), 1.5, &mut out);
    assert_eq!(out, vec![1]);
    let f = Frustum::new(eye, DVec3::X, DVec3::Y, 0.01, 1.0, 1.0);
    tree.in_frustum(&f, &mut out);
    assert_eq!(sorted(out), vec![0, 1]);
}

fn real_catalog() -> Catalog {
    // Celestia's catalogs as `catalogs/` ships them, and the community add-on of tests/data.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut c = Catalog::new();
    for f in [
        "catalogs/galaxies.dsc",
        "catalogs/globulars.dsc",
        "catalogs/openclusters.dsc",
        "tests/data/celestia/community/LukeCEL-spritestest/nebulae.dsc",
    ] {
        let reports = c.load_path(&root.join(f)).expect("readable");
        assert!(reports.iter().all(|r| r.errors().next().is_none()));
    }
    c
}

#[test]
fn real_catalogs_match_brute_force() {
    let catalog = real_catalog();
    let items: Vec<OctreeItem> = catalog
        .objects()
        .iter()
        .map(|o| OctreeItem {
            center_ly: o.position_ly,
            radius_ly: o.bounding_radius_ly(),
        })
        .collect();
    let tree = Octree::from_catalog(&catalog);
    assert_eq!(tree.len(), catalog.len());
    let mut rng = Rng(0xdee9_5c1e_0000_0001);
    let mut out = Vec::new();
    let mut selected = 0;
    let mut picked = 0;
    for q in 0..300 {
        let o = &catalog.objects()[(rng.next() % catalog.len() as u64) as usize];
        // The residency rule: objects within 250 ly of a camera near an object.
        let camera = o.position_ly + rng.vec(300.0);
        tree.within_distance(camera, 250.0, &mut out);
        let want = brute_distance(&items, camera, 250.0);
        selected += want.len();
        assert_eq!(sorted(out.clone()), want, "#{q} near {}", o.name());
        // The view from the Sun, or from near the object, in a random direction.
        let eye = if q % 2 == 0 { DVec3::ZERO } else { camera };
        let f = Frustum::new(
            eye,
            rng.dir(),
            DVec3::Y,
            rng.range(0.01, 1.5),
            16.0 / 9.0,
            1e-3,
        );
        tree.in_frustum(&f, &mut out);
        assert_eq!(sorted(out.clone()), brute_frustum(&items, &f), "#{q}");
        // Clicking towards the object; open clusters are not pickable in Celestia.
        let accept =
            |i: u32| catalog.objects()[i as usize].object_type() != ObjectType::OpenCluster;
        let dir = o.position_ly - eye + rng.vec(1.0);
        let hit = tree.pick(eye, dir, accept);
        assert_eq!(
            hit,
            brute_pick(&items, eye, dir, accept),
            "#{q} towards {}",
            o.name()
        );
        picked += usize::from(hit.is_some());
    }
    assert!(selected > 0, "some residency queries select something");
    assert!(
        picked > 100,
        "most rays towards an object hit something: {picked}"
    );
    // From the Sun, inside the Milky Way: the ray in any direction starts inside it.
    let mw = catalog.find("Milky Way").expect("Milky Way");
    let hit = tree.pick(DVec3::ZERO, DVec3::new(0.3, -0.2, 1.0), |i| {
        i as usize == mw
    });
    assert_eq!(hit, Some((mw as u32, 0.0)));
}
