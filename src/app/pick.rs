//! What a click selects: the deep-sky object whose sphere the click's ray enters first
//! ([`crate::octree::Octree::pick`]) or the brightest star drawn within
//! [`STAR_PICK_RADIUS_PX`] of the click (the star octree's magnitude-limited frustum query,
//! then the projection the star pass uses), whichever is nearer to the click on screen (a
//! deep-sky object by its centre; one around the camera, or whose centre is behind it, is
//! farther than any star under the cursor).
//! Pure functions of the camera and the catalogs, so the window's `pick` stays a few lines
//! and the choice is unit-tested with synthetic stars.

use glam::{DVec2, DVec3};

use crate::catalog::{CatalogRef, ObjectType};
use crate::star_octree::{StarOctree, StarQuery};
use crate::universe::Universe;
use crate::view::Camera;
use crate::view::starlight::apparent_magnitude;

/// A star counts as under the cursor within this many pixels of its centre (a faint star
/// draws as a disc of [`crate::view::starlight::DEFAULT_DISC_SIZE_PX`]).
pub const STAR_PICK_RADIUS_PX: f64 = 6.0;

/// A star's candidate: its index, its apparent magnitude from the camera, and its distance
/// from the click on screen in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarHit {
    pub index: u32,
    pub app_mag: f64,
    pub distance_px: f64,
}

/// The brightest star (smallest apparent magnitude; ties to the nearer on screen, then the
/// lower index) among `octree`'s stars that are no fainter than `limit_app_mag`, in view,
/// and within `radius_px` of pixel position `at` (window pixels, the cursor's frame: (0, 0)
/// the top left corner). `star(i)` gives star `i`'s position and absolute magnitude, and
/// `None` for stars that cannot be picked (barycenters).
pub fn brightest_star_near(
    octree: &StarOctree,
    star: impl Fn(u32) -> Option<(DVec3, f64)>,
    camera: &Camera,
    size: [u32; 2],
    at: [f64; 2],
    radius_px: f64,
    limit_app_mag: f64,
) -> Option<StarHit> {
    let frustum = Universe::frustum(camera, size);
    let mut hits = Vec::new();
    octree.query(
        &StarQuery {
            observer_ly: camera.position_ly,
            limit_app_mag,
            frustum: Some(&frustum),
        },
        &mut hits,
    );
    let projection = camera.projection(size);
    let click = DVec2::from_array(at);
    hits.into_iter()
        .filter_map(|i| {
            let (pos_ly, abs_mag) = star(i)?;
            let rel = camera.view_from_world(pos_ly);
            let px = projection.pixel_of_view(rel)?;
            let distance_px = px.distance(click);
            (distance_px <= radius_px).then(|| StarHit {
                index: i,
                app_mag: apparent_magnitude(abs_mag, rel.length()),
                distance_px,
            })
        })
        .min_by(|a, b| {
            a.app_mag
                .total_cmp(&b.app_mag)
                .then(a.distance_px.total_cmp(&b.distance_px))
                .then(a.index.cmp(&b.index))
        })
}

/// What a click at `at` selects, if anything: see the module docs. `limit_app_mag` is the
/// faintest magnitude drawn (a star that is not drawn cannot be clicked).
pub fn pick(
    universe: &Universe,
    camera: &Camera,
    size: [u32; 2],
    at: [f64; 2],
    limit_app_mag: f64,
) -> Option<CatalogRef> {
    let catalog = &universe.catalog;
    let dir = camera.pixel_dir(size, at[0] - 0.5, at[1] - 0.5);
    let deep_sky = universe
        .octree
        .pick(camera.position_ly, dir, |i| {
            catalog
                .get(i as usize)
                .is_some_and(|o| o.clickable && o.object_type() != ObjectType::OpenCluster)
        })
        .map(|(i, t)| {
            // Inside its sphere (t = 0: the Milky Way, seen from the Sun) every click is on
            // it, so it is nowhere in particular on screen: any star under the cursor wins.
            let centre = catalog.get(i as usize).map(|o| o.position_ly);
            let px = if t > 0.0 {
                screen_distance(camera, size, at, centre)
            } else {
                f64::INFINITY
            };
            (i as usize, px)
        });
    let stars = catalog.stars().stars();
    let star = brightest_star_near(
        &universe.star_octree,
        |i| {
            let s = stars.get(i as usize)?;
            (!s.is_barycenter()).then(|| (s.pos_ly, f64::from(s.abs_mag)))
        },
        camera,
        size,
        at,
        STAR_PICK_RADIUS_PX,
        limit_app_mag,
    );
    nearer(deep_sky, star)
}

/// How far from `at` the centre `centre_ly` appears, in pixels; infinite when it cannot be
/// projected (behind the camera while the click's ray still enters its sphere).
fn screen_distance(camera: &Camera, size: [u32; 2], at: [f64; 2], centre_ly: Option<DVec3>) -> f64 {
    centre_ly
        .and_then(|c| {
            camera
                .projection(size)
                .pixel_of_view(camera.view_from_world(c))
        })
        .map_or(f64::INFINITY, |px| px.distance(DVec2::from_array(at)))
}

/// The deep-sky hit `(index, its centre's distance from the click in px)` or the star hit,
/// whichever is nearer to the click; a tie goes to the deep-sky object.
fn nearer(deep_sky: Option<(usize, f64)>, star: Option<StarHit>) -> Option<CatalogRef> {
    match (deep_sky, star) {
        (Some((_, d_px)), Some(s)) if s.distance_px < d_px => {
            Some(CatalogRef::Star(s.index as usize))
        }
        (Some((d, _)), _) => Some(CatalogRef::DeepSky(d)),
        (None, Some(s)) => Some(CatalogRef::Star(s.index as usize)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::DEFAULT_FOV_Y_DEG;

    const SIZE: [u32; 2] = [320, 240];

    /// Looking down −z from the origin (view axes = world axes).
    fn camera() -> Camera {
        Camera::look_at(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::Y,
            DEFAULT_FOV_Y_DEG.to_radians(),
        )
    }

    /// The world position `distance_ly` away whose pixel is `(x, y)`, by the pinhole model
    /// written out here (SPEC §6), not through the code under test.
    fn at_pixel(x: f64, y: f64, distance_ly: f64) -> DVec3 {
        let t = (DEFAULT_FOV_Y_DEG.to_radians() / 2.0).tan();
        let aspect = f64::from(SIZE[0]) / f64::from(SIZE[1]);
        let vx = (2.0 * x / f64::from(SIZE[0]) - 1.0) * t * aspect;
        let vy = (1.0 - 2.0 * y / f64::from(SIZE[1])) * t;
        DVec3::new(vx, vy, -1.0).normalize() * distance_ly
    }

    /// Absolute magnitude for apparent `m` at `d` ly: M = m − 5·log10(d / 32.6156).
    fn abs_for(m: f64, d: f64) -> f64 {
        m - 5.0 * (d / 32.6156).log10()
    }

    fn pick_among(stars: &[(DVec3, f64)], at: [f64; 2], limit: f64) -> Option<StarHit> {
        let octree = StarOctree::from_points(stars);
        brightest_star_near(
            &octree,
            |i| stars.get(i as usize).copied(),
            &camera(),
            SIZE,
            at,
            STAR_PICK_RADIUS_PX,
            limit,
        )
    }

    #[test]
    fn the_brightest_star_within_the_radius_wins() {
        let stars = vec![
            // 0: 3 px from the click, magnitude 4.
            (at_pixel(103.0, 100.0, 10.0), abs_for(4.0, 10.0)),
            // 1: 5 px away, magnitude 2 (far away but bright): the pick.
            (at_pixel(100.0, 105.0, 500.0), abs_for(2.0, 500.0)),
            // 2: 8 px away, magnitude −1: outside the radius.
            (at_pixel(108.0, 100.0, 50.0), abs_for(-1.0, 50.0)),
            // 3: on the click but fainter than the limit.
            (at_pixel(100.0, 100.0, 5.0), abs_for(7.0, 5.0)),
            // 4: behind the camera, in the click's direction reversed.
            (-at_pixel(100.0, 100.0, 5.0), abs_for(-5.0, 5.0)),
        ];
        let hit = pick_among(&stars, [100.0, 100.0], 6.5).expect("a star");
        assert_eq!(hit.index, 1, "{hit:?}");
        assert!((hit.app_mag - 2.0).abs() < 1e-9, "{hit:?}");
        assert!((hit.distance_px - 5.0).abs() < 1e-6, "{hit:?}");
        // With a fainter limit the magnitude-7 star on the click is still fainter than
        // magnitude 2: the same pick. Without star 1, star 0 wins.
        assert_eq!(
            pick_among(&stars, [100.0, 100.0], 9.0).map(|h| h.index),
            Some(1)
        );
        assert_eq!(
            pick_among(&stars[..1], [100.0, 100.0], 6.5).map(|h| h.index),
            Some(0)
        );
        // Nothing within the radius: no pick.
        assert_eq!(pick_among(&stars, [200.0, 50.0], 9.0), None);
        // The star behind the camera is never picked, whatever its brightness.
        assert_eq!(pick_among(&stars[4..], [100.0, 100.0], 15.0), None);
    }

    #[test]
    fn unpickable_stars_are_skipped_and_ties_go_to_the_nearer() {
        let stars = vec![
            (at_pixel(50.0, 60.0, 10.0), abs_for(3.0, 10.0)),
            (at_pixel(52.0, 60.0, 20.0), abs_for(3.0, 20.0)),
            (at_pixel(50.0, 61.0, 20.0), abs_for(0.0, 20.0)),
        ];
        let octree = StarOctree::from_points(&stars);
        // Star 2 is a barycenter here (no position to pick): of the equal stars, the one
        // 1 px from the click beats the one 1 px further.
        let hit = brightest_star_near(
            &octree,
            |i| (i != 2).then(|| stars[i as usize]),
            &camera(),
            SIZE,
            [51.0, 60.0],
            STAR_PICK_RADIUS_PX,
            6.5,
        )
        .expect("a star");
        assert_eq!(hit.index, 0, "{hit:?}");
    }

    #[test]
    fn the_nearer_on_screen_of_a_star_and_a_deep_sky_object_wins() {
        let star = |px| StarHit {
            index: 7,
            app_mag: 1.0,
            distance_px: px,
        };
        assert_eq!(
            nearer(Some((3, 40.0)), Some(star(2.0))),
            Some(CatalogRef::Star(7))
        );
        assert_eq!(
            nearer(Some((3, 1.0)), Some(star(2.0))),
            Some(CatalogRef::DeepSky(3))
        );
        assert_eq!(
            nearer(Some((3, 2.0)), Some(star(2.0))),
            Some(CatalogRef::DeepSky(3))
        );
        assert_eq!(nearer(None, Some(star(2.0))), Some(CatalogRef::Star(7)));
        assert_eq!(nearer(Some((3, 0.0)), None), Some(CatalogRef::DeepSky(3)));
        // Around the camera (the Milky Way): any star under the cursor is nearer.
        assert_eq!(
            nearer(Some((3, f64::INFINITY)), Some(star(6.0))),
            Some(CatalogRef::Star(7))
        );
        assert_eq!(
            nearer(Some((3, f64::INFINITY)), None),
            Some(CatalogRef::DeepSky(3))
        );
        assert_eq!(nearer(None, None), None);
    }
}
