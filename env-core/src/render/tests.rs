//! Frame-level tests of the renderer against independent references: nalgebra's look-at and
//! perspective matrices for where things land, hand-computed shading and blending, and a
//! brute-force (unculled) render for the culling.

use super::*;
use nalgebra::{Isometry3, Perspective3, Point3, Unit, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};

const W: usize = 160;
const H: usize = 120;

fn red() -> Material {
    Material::opaque([0.9, 0.1, 0.1])
}

/// A planar-model-like scene in a y-up world: striped cylinder on the ground, foot box, telescopic
/// capsule, lump-mass sphere.
fn planar_scene(roll: f64) -> Scene {
    let mut s = Scene::new(Vector3::y());
    let r = 0.25;
    let axis_z = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let spin = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    let pose = Isometry3::from_parts(Vector3::new(0.0, r, 0.0).into(), spin * axis_z);
    s.cylinder(pose, r, 0.3, 8, Material::opaque([0.85, 0.55, 0.2]));
    s.cuboid(
        Isometry3::translation(0.0, 2.0 * r + 0.03, 0.0),
        Vector3::new(0.12, 0.03, 0.06),
        Material::opaque([0.3, 0.3, 0.35]),
    );
    s.capsule(
        Point3::new(0.0, 2.0 * r + 0.06, 0.0),
        Point3::new(0.05, 1.4, 0.0),
        0.03,
        Material::opaque([0.6, 0.6, 0.65]),
    );
    s.sphere(
        Point3::new(0.05, 1.4, 0.0),
        0.1,
        Material::opaque([0.2, 0.4, 0.85]),
    );
    s
}

/// Independent pinhole projection: nalgebra's right-handed view and OpenGL perspective matrices.
fn project(cam: &Camera, p: &Point3<f64>) -> (f64, f64) {
    let view = Isometry3::look_at_rh(&cam.eye, &cam.target, &cam.up);
    let proj = Perspective3::new(W as f64 / H as f64, cam.fovy, 0.01, 100.0);
    let ndc = proj.project_point(&(view * p));
    (
        (ndc.x + 1.0) * 0.5 * W as f64,
        (1.0 - ndc.y) * 0.5 * H as f64,
    )
}

/// Pixel-centre centroid and count of the pixels showing primitive `k`.
fn centroid(r: &Renderer, k: usize) -> (f64, f64, usize) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0);
    for y in 0..r.height() {
        for x in 0..r.width() {
            if r.pixel_hit(x, y) == Some(PixelHit::Primitive(k)) {
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
                n += 1;
            }
        }
    }
    (sx / n as f64, sy / n as f64, n)
}

fn side_camera(target: Point3<f64>) -> Camera {
    Camera::side(target, 3.0, &WorldFrame::y_up()).unwrap()
}

#[test]
fn frame_is_not_blank() {
    let mut r = Renderer::new(W, H).unwrap();
    let rgb = r
        .render(&planar_scene(0.0), &side_camera(Point3::new(0.0, 0.7, 0.0)))
        .unwrap()
        .to_vec();
    let mut colors: Vec<[u8; 3]> = rgb.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    colors.sort();
    colors.dedup();
    assert!(colors.len() > 50, "only {} distinct colors", colors.len());
    let mut seen = [0usize; 4];
    let (mut sky, mut ground) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            match r.pixel_hit(x, y).unwrap() {
                PixelHit::Sky => sky += 1,
                PixelHit::Ground => ground += 1,
                PixelHit::Primitive(k) => seen[k] += 1,
            }
        }
    }
    assert!(sky > 0 && ground > 0, "sky {sky}, ground {ground}");
    assert!(
        seen.iter().all(|&n| n > 0),
        "every primitive is visible: {seen:?}"
    );
}

#[test]
fn sphere_and_capsule_land_where_a_pinhole_projection_says() {
    let cam = Camera::look_at(
        Point3::new(0.7, 1.6, 4.0),
        Point3::new(0.0, 0.8, 0.0),
        Vector3::y(),
        0.9,
    )
    .unwrap();
    let mut s = Scene::new(Vector3::y());
    let c = Point3::new(-0.6, 1.1, 0.3);
    s.sphere(c, 0.15, red());
    let (a, b) = (Point3::new(0.3, 0.4, -0.2), Point3::new(0.9, 1.3, 0.4));
    s.capsule(a, b, 0.05, Material::opaque([0.1, 0.8, 0.2]));
    let mut r = Renderer::new(W, H).unwrap();
    r.render(&s, &cam).unwrap();

    let (px, py) = project(&cam, &c);
    let (cx, cy, n) = centroid(&r, 0);
    assert!(n > 20, "sphere covers {n} pixels");
    assert!(
        (cx - px).hypot(cy - py) < 1.0,
        "sphere centroid ({cx}, {cy}) vs projection ({px}, {py})"
    );

    // The capsule covers the projections of its end points and its midpoint...
    for p in [a, b, nalgebra::center(&a, &b)] {
        let (x, y) = project(&cam, &p);
        assert_eq!(
            r.pixel_hit(x as usize, y as usize),
            Some(PixelHit::Primitive(1)),
            "at {p}"
        );
    }
    // ...and ends where the projection of its far cap does: 3 px past it along the axis is free.
    let (ax, ay) = project(&cam, &a);
    let (bx, by) = project(&cam, &b);
    let len = (bx - ax).hypot(by - ay);
    let tip = b + (b - a).normalize() * 0.05;
    let (tx, ty) = project(&cam, &tip);
    for (s, expect) in [(-1.5, true), (3.0, false)] {
        let x = tx + (bx - ax) / len * s;
        let y = ty + (by - ay) / len * s;
        let hit = r.pixel_hit(x as usize, y as usize) == Some(PixelHit::Primitive(1));
        assert_eq!(hit, expect, "{s} px from the projected tip");
    }
}

#[test]
fn identical_scenes_give_identical_frames_at_any_thread_split() {
    let scene = planar_scene(0.4);
    let cam = Camera::three_quarter(Point3::new(0.0, 0.7, 0.0), 3.0, &WorldFrame::y_up()).unwrap();
    let mut r1 = Renderer::new(W, H).unwrap();
    let first = r1.render(&scene, &cam).unwrap().to_vec();
    assert_eq!(r1.render(&scene, &cam).unwrap(), &first[..]);
    let mut r2 = Renderer::new(W, H).unwrap();
    r2.set_parallel(true);
    assert_eq!(r2.render(&scene, &cam).unwrap(), &first[..]);
}

#[test]
fn culling_changes_no_pixel() {
    let mut scene = planar_scene(0.2);
    ghost(&mut scene, 0.4);
    scene.arrow(
        Point3::new(-0.8, 1.2, 0.0),
        Point3::new(-0.1, 1.2, 0.1),
        0.02,
        red(),
    );
    // A primitive straddling the eye plane and one behind the camera.
    scene.sphere(Point3::new(0.0, 1.0, 3.1), 0.5, red());
    scene.sphere(Point3::new(0.0, 1.0, 6.0), 0.5, red());
    for view in [View::Side, View::Front, View::ThreeQuarter] {
        let cam =
            Camera::preset(view, Point3::new(0.0, 0.7, 0.0), 3.0, &WorldFrame::y_up()).unwrap();
        let mut culled = Renderer::new(W, H).unwrap();
        let mut brute = Renderer::new(W, H).unwrap();
        brute.set_culling(false);
        let a = culled.render(&scene, &cam).unwrap().to_vec();
        assert_eq!(brute.render(&scene, &cam).unwrap(), &a[..], "{view:?}");
    }
}

#[test]
fn a_diagonal_limb_is_tested_only_in_the_tiles_along_it() {
    // A thin capsule corner to corner: its bounding rectangle is the whole frame, its stadium a
    // band a few tiles wide.
    let cam = Camera::look_at(
        Point3::new(0.0, 0.0, 3.0),
        Point3::origin(),
        Vector3::y(),
        0.9,
    )
    .unwrap();
    let mut s = Scene::new(Vector3::y());
    s.ground = None;
    s.capsule(
        Point3::new(-1.2, -0.9, 0.0),
        Point3::new(1.2, 0.9, 0.0),
        0.03,
        red(),
    );
    let (w, h) = (480, 480);
    let mut culled = Renderer::new(w, h).unwrap();
    let mut brute = Renderer::new(w, h).unwrap();
    brute.set_culling(false);
    let a = culled.render(&s, &cam).unwrap().to_vec();
    assert_eq!(brute.render(&s, &cam).unwrap(), &a[..]);
    let tiles = 30 * 30;
    assert_eq!(brute.binned_pairs(), tiles);
    // The band: about sqrt(2) * 30 tiles along the diagonal, times its width of ~3 tiles.
    assert!(
        culled.binned_pairs() < tiles / 4,
        "{} of {tiles} tiles",
        culled.binned_pairs()
    );
    let covered = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| culled.pixel_hit(x, y) == Some(PixelHit::Primitive(0)))
        .count();
    assert!(covered > 2000, "{covered}");
}

/// A translucent copy of the planar scene's upright parts, shifted forward.
fn ghost(scene: &mut Scene, alpha: f64) {
    let m = Material::translucent([0.3, 0.9, 0.4], alpha);
    scene.capsule(
        Point3::new(0.3, 0.56, 0.0),
        Point3::new(0.45, 1.4, 0.0),
        0.03,
        m,
    );
    scene.sphere(Point3::new(0.45, 1.4, 0.0), 0.1, m);
}

#[test]
fn buffers_are_not_reallocated_after_the_first_frame() {
    let mut r = Renderer::new(W, H).unwrap();
    let cam = side_camera(Point3::new(0.0, 0.7, 0.0));
    let mut scene = planar_scene(0.0);
    ghost(&mut scene, 0.5);
    r.render(&scene, &cam).unwrap();
    let fp = r.buffer_fingerprint();
    let scene_fp = (
        scene.primitives.as_ptr() as usize,
        scene.primitives.capacity(),
    );
    for k in 1..6 {
        // The env's per-frame cycle: clear, push the same number of primitives, render.
        let next = planar_scene(0.1 * k as f64);
        scene.clear();
        for p in &next.primitives {
            scene.push(p.shape, p.material);
        }
        ghost(&mut scene, 0.5);
        r.render(&scene, &cam).unwrap();
        assert_eq!(r.buffer_fingerprint(), fp, "frame {k}");
        assert_eq!(
            (
                scene.primitives.as_ptr() as usize,
                scene.primitives.capacity()
            ),
            scene_fp
        );
    }
}

#[test]
fn translucent_primitives_blend_over_what_is_behind_them() {
    let cam = side_camera(Point3::new(0.0, 1.0, 0.0));
    let wall = |s: &mut Scene| {
        s.cuboid(
            Isometry3::translation(0.0, 1.0, -0.5),
            Vector3::new(1.5, 1.0, 0.05),
            Material::opaque([0.2, 0.3, 0.8]),
        )
    };
    let ball = Point3::new(0.2, 1.1, 0.2);
    let alpha = 0.4;
    let render = |with_ball: Option<f64>| {
        let mut s = Scene::new(Vector3::y());
        wall(&mut s);
        if let Some(a) = with_ball {
            s.sphere(ball, 0.3, Material::translucent([0.9, 0.8, 0.1], a));
        }
        let mut r = Renderer::new(W, H).unwrap();
        let rgb = r.render(&s, &cam).unwrap().to_vec();
        (r, rgb)
    };
    let (_, behind) = render(None);
    let (solid_r, solid) = render(Some(1.0));
    let (ghost_r, blended) = render(Some(alpha));
    let mut checked = 0;
    for y in 0..H {
        for x in 0..W {
            let i = (y * W + x) * 3;
            if solid_r.pixel_hit(x, y) == Some(PixelHit::Primitive(1)) {
                // The translucent ball is not what pixel_hit reports: the wall behind it is.
                assert_ne!(ghost_r.pixel_hit(x, y), Some(PixelHit::Primitive(1)));
                for ch in 0..3 {
                    let expect =
                        alpha * solid[i + ch] as f64 + (1.0 - alpha) * behind[i + ch] as f64;
                    let got = blended[i + ch] as f64;
                    assert!(
                        (got - expect).abs() <= 1.0,
                        "pixel ({x}, {y}) ch {ch}: {got} vs {expect}"
                    );
                }
                checked += 1;
            } else {
                assert_eq!(
                    &blended[i..i + 3],
                    &behind[i..i + 3],
                    "pixel ({x}, {y}) off the ball"
                );
            }
        }
    }
    assert!(checked > 200, "ball covers {checked} pixels");

    // A ghost entirely behind the wall does not show.
    let mut s = Scene::new(Vector3::y());
    wall(&mut s);
    s.sphere(
        Point3::new(0.0, 1.0, -1.5),
        0.3,
        Material::translucent([0.9, 0.8, 0.1], alpha),
    );
    let mut r = Renderer::new(W, H).unwrap();
    assert_eq!(r.render(&s, &cam).unwrap(), &behind[..]);
}

#[test]
fn lambert_shading_of_a_face_matches_the_formula() {
    // A box face squarely facing the camera along +z, light from a known direction.
    let mut s = Scene::new(Vector3::y());
    s.ground = None;
    let rgb = [0.8, 0.6, 0.4];
    s.cuboid(
        Isometry3::translation(0.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.1),
        Material::opaque(rgb),
    );
    s.lighting.light = Unit::new_normalize(Vector3::new(0.3, 0.5, 1.0));
    s.lighting.ambient = 0.3;
    let cam = Camera::look_at(
        Point3::new(0.0, 0.0, 3.0),
        Point3::origin(),
        Vector3::y(),
        0.8,
    )
    .unwrap();
    let mut r = Renderer::new(W, H).unwrap();
    let out = r.render(&s, &cam).unwrap();
    let n = Vector3::z();
    let k = 0.3 * (0.75 + 0.25 * n.dot(&Vector3::y())) + 0.7 * n.dot(&s.lighting.light);
    let i = (H / 2 * W + W / 2) * 3;
    for ch in 0..3 {
        let expect = rgb[ch] * k * 255.0;
        assert!(
            (out[i + ch] as f64 - expect).abs() <= 0.5 + 1e-9,
            "ch {ch}: {} vs {expect}",
            out[i + ch]
        );
    }
    // Just below the horizontal the sky gradient is clamped to the horizon color.
    assert_eq!(r.pixel_hit(0, H / 2), Some(PixelHit::Sky));
    let sky = s.lighting.sky_horizon.map(|c| (c * 255.0 + 0.5) as u8);
    let i = H / 2 * W * 3;
    assert_eq!(&r.frame()[i..i + 3], &sky);
}

#[test]
fn presets_look_at_the_target_from_their_side() {
    let frame = WorldFrame::z_up();
    let target = Point3::new(1.0, -0.5, 0.9);
    for view in [View::Side, View::Front, View::ThreeQuarter] {
        let cam = Camera::preset(view, target, 2.5, &frame).unwrap();
        assert!(((cam.eye - target).norm() - 2.5).abs() < 1e-12);
        let (px, py) = project(&cam, &target);
        assert!((px - W as f64 / 2.0).abs() < 1e-9 && (py - H as f64 / 2.0).abs() < 1e-9);
        // A small sphere at the target renders at the image centre.
        let mut s = Scene::new(Vector3::z());
        s.sphere(target, 0.05, red());
        let mut r = Renderer::new(W, H).unwrap();
        r.render(&s, &cam).unwrap();
        let (cx, cy, _) = centroid(&r, 0);
        assert!(
            (cx - W as f64 / 2.0).abs() < 0.5 && (cy - H as f64 / 2.0).abs() < 0.5,
            "{view:?}"
        );

        let off = (cam.eye - target).normalize();
        let along = |v: Vector3<f64>| off.dot(&v);
        match view {
            // Side: from the lateral axis (forward × up = −y here), no forward component.
            View::Side => assert!(along(-Vector3::y()) > 0.95 && along(Vector3::x()).abs() < 1e-12),
            View::Front => assert!(along(Vector3::x()) > 0.95 && along(Vector3::y()).abs() < 1e-12),
            View::ThreeQuarter => {
                assert!(
                    along(Vector3::x()) > 0.5
                        && along(-Vector3::y()) > 0.5
                        && along(Vector3::z()) > 0.3
                )
            }
        }
        // Tracking keeps the offset.
        let mut moved = cam;
        moved.track(target + Vector3::new(0.4, 0.0, 0.0));
        assert!((moved.eye - cam.eye - Vector3::new(0.4, 0.0, 0.0)).norm() < 1e-12);
    }
    assert!(View::parse("three_quarter").is_ok());
    let e = View::parse("top").unwrap_err().to_string();
    assert!(e.contains("camera") && e.contains("\"side\""), "{e}");
}

#[test]
fn the_cylinder_texture_shows_rolling() {
    let cam = side_camera(Point3::new(0.0, 0.5, 0.0));
    let mut r = Renderer::new(W, H).unwrap();
    let base = r.render(&planar_scene(0.0), &cam).unwrap().to_vec();
    let diff = |a: &[u8], b: &[u8]| a.chunks(3).zip(b.chunks(3)).filter(|(x, y)| x != y).count();
    // Half a sector (8 sectors): the pattern visibly changes.
    let half = r.render(&planar_scene(PI / 8.0), &cam).unwrap().to_vec();
    assert!(diff(&base, &half) > 100, "{}", diff(&base, &half));
    // A whole light+dark period (2 sectors) maps the pattern onto itself, up to sector edges.
    let period = r.render(&planar_scene(PI / 2.0), &cam).unwrap().to_vec();
    assert!(
        diff(&base, &period) < diff(&base, &half) / 10,
        "{}",
        diff(&base, &period)
    );
}

#[test]
fn stripe_sectors_match_the_angle_about_the_axis() {
    // The atan2-free sector test against the sector index floor(N·atan2(z, x) / 2π), for even
    // counts (boundary lines) and odd ones (the atan2 path), away from the sector edges.
    use super::geom::Cylinder;
    for stripes in [2u32, 4, 6, 8, 16, 3, 18] {
        let cyl = Cylinder::new(
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            1.0,
            nalgebra::Matrix3::identity(),
            stripes,
        );
        for k in 0..997 {
            let theta = std::f64::consts::TAU * (k as f64 + 0.37) / 997.0;
            let sector = (theta * stripes as f64 / std::f64::consts::TAU) as u32;
            let frac = theta * stripes as f64 / std::f64::consts::TAU - sector as f64;
            if !(1e-6..1.0 - 1e-6).contains(&frac) {
                continue;
            }
            let p = Vector3::new(theta.cos(), 0.3, theta.sin());
            let expect = if sector % 2 == 0 { 1.0 } else { 0.5 };
            assert_eq!(
                cyl.texture(&p, 0.5),
                expect,
                "{stripes} stripes, θ = {theta}"
            );
        }
    }
}

#[test]
fn bad_input_is_an_error_naming_the_parameter() {
    let e = Renderer::new(0, 480).unwrap_err();
    assert!(
        matches!(
            e,
            RenderError::InvalidSize {
                param: "width",
                value: 0
            }
        ),
        "{e}"
    );
    let e = Renderer::new(480, 1_000_000).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("height must be between 1 and 8192"),
        "{e}"
    );

    let cam = side_camera(Point3::new(0.0, 0.7, 0.0));
    let mut r = Renderer::new(8, 8).unwrap();
    let mut s = planar_scene(0.0);
    s.sphere(Point3::origin(), -1.0, red());
    let e = r.render(&s, &cam).unwrap_err().to_string();
    assert!(
        e.contains("primitives[4].radius") && e.contains("> 0"),
        "{e}"
    );
    let mut s = planar_scene(0.0);
    s.capsule(
        Point3::new(f64::NAN, 0.0, 0.0),
        Point3::origin(),
        0.1,
        red(),
    );
    assert!(r
        .render(&s, &cam)
        .unwrap_err()
        .to_string()
        .contains("primitives[4].a"));
    let mut s = planar_scene(0.0);
    s.sphere(Point3::origin(), 1.0, Material::translucent([0.5; 3], 0.0));
    assert!(r
        .render(&s, &cam)
        .unwrap_err()
        .to_string()
        .contains("alpha"));

    let e = Camera::look_at(Point3::origin(), Point3::origin(), Vector3::y(), 0.8).unwrap_err();
    assert!(e.to_string().contains("eye and target"), "{e}");
    let e = Camera::look_at(
        Point3::origin(),
        Point3::new(0.0, 1.0, 0.0),
        Vector3::y(),
        0.8,
    )
    .unwrap_err();
    assert!(e.to_string().contains("camera.up"), "{e}");
    let e = Camera::look_at(
        Point3::origin(),
        Point3::new(0.0, 0.0, 1.0),
        Vector3::y(),
        PI,
    )
    .unwrap_err();
    assert!(e.to_string().contains("camera.fovy"), "{e}");
    let e = Camera::side(Point3::origin(), -2.0, &WorldFrame::y_up()).unwrap_err();
    assert!(e.to_string().contains("distance"), "{e}");
}

/// Development aid: `cargo test -p env-core render::tests::write_debug_pngs -- --ignored` writes
/// the three presets of the test scenes to /tmp for looking at.
#[test]
#[ignore]
fn write_debug_pngs() {
    let mut scene = planar_scene(0.3);
    ghost(&mut scene, 0.35);
    scene.arrow(
        Point3::new(-0.9, 1.2, 0.0),
        Point3::new(-0.15, 1.3, 0.0),
        0.02,
        red(),
    );
    let mut r = Renderer::new(480, 480).unwrap();
    for (name, view) in [
        ("side", View::Side),
        ("front", View::Front),
        ("three_quarter", View::ThreeQuarter),
    ] {
        let cam =
            Camera::preset(view, Point3::new(0.0, 0.75, 0.0), 2.6, &WorldFrame::y_up()).unwrap();
        let rgb = r.render(&scene, &cam).unwrap().to_vec();
        write_png(format!("/tmp/geta_render_{name}.png"), 480, 480, &rgb).unwrap();
    }
}

#[test]
fn contact_shadows_darken_the_ground_around_the_light_projection() {
    let cam = Camera::three_quarter(Point3::new(0.0, 0.3, 0.0), 3.0, &WorldFrame::y_up()).unwrap();
    let center = Point3::new(0.0, 0.3, 0.0);
    let mut with = Scene::new(Vector3::y());
    with.sphere(center, 0.3, red());
    let without = Scene::new(Vector3::y());
    let mut r = Renderer::new(W, H).unwrap();
    let lit = r.render(&without, &cam).unwrap().to_vec();
    let shadowed = r.render(&with, &cam).unwrap().to_vec();

    // The sphere touches the ground: full strength 0.45 within 0.5 × 1.3 r of the point where the
    // light ray through its centre meets the ground, nothing beyond 1.3 r.
    let l = with.lighting.light.into_inner();
    let foot = center - l * (center.y / l.y);
    let (inner, outer) = (0.5 * 1.3 * 0.3, 1.3 * 0.3);
    // Independent ray–plane intersection through nalgebra's inverse view and projection.
    let view = Isometry3::look_at_rh(&cam.eye, &cam.target, &cam.up);
    let proj = Perspective3::new(W as f64 / H as f64, cam.fovy, 0.01, 100.0);
    let (mut full, mut darkened) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            if r.pixel_hit(x, y) != Some(PixelHit::Ground) {
                continue;
            }
            let ndc = Point3::new(
                (x as f64 + 0.5) / W as f64 * 2.0 - 1.0,
                1.0 - (y as f64 + 0.5) / H as f64 * 2.0,
                0.5,
            );
            let on_ray = view.inverse() * proj.unproject_point(&ndc);
            let dir = on_ray - cam.eye;
            let ground = cam.eye + dir * (-cam.eye.y / dir.y);
            let dist = (ground - foot).norm();
            let i = (y * W + x) * 3;
            for ch in 0..3 {
                let (s, l) = (shadowed[i + ch] as f64, lit[i + ch] as f64);
                assert!(s <= l, "shadows never brighten ({x}, {y})");
                if dist > outer + 1e-3 {
                    assert_eq!(
                        s, l,
                        "ground at {dist:.3} m from the shadow centre is untouched"
                    );
                } else if dist < inner - 1e-3 {
                    assert!(
                        (s - 0.55 * l).abs() <= 1.0,
                        "({x}, {y}) ch {ch}: {s} vs 0.55 × {l}"
                    );
                }
            }
            full += (dist < inner - 1e-3) as usize;
            darkened += (shadowed[i..i + 3] != lit[i..i + 3]) as usize;
        }
    }
    assert!(
        full > 20 && darkened > full,
        "full {full}, darkened {darkened}"
    );
}

#[test]
fn exported_rows_rebuild_the_primitives() {
    use nalgebra::Quaternion;
    let mut s = planar_scene(0.3);
    let (a, b) = (Point3::new(0.3, 0.4, -0.2), Point3::new(0.9, 1.3, 0.4));
    s.capsule(a, b, 0.05, red());
    s.arrow(b, a, 0.02, Material::translucent([0.1, 0.2, 0.3], 0.5));
    s.capsule(a, a + Vector3::new(0.0, -1.0, 0.0), 0.05, red());
    let mut rows = Vec::new();
    s.export(&mut rows);
    assert_eq!(rows.len(), s.primitives.len() * EXPORT_ROW);
    let row = |k: usize| &rows[k * EXPORT_ROW..(k + 1) * EXPORT_ROW];
    let pose = |r: &[f64]| {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(r[4], r[5], r[6], r[7]));
        (Point3::new(r[1], r[2], r[3]), q)
    };
    // The capsule: its end points are the position ± half length along the local y axis.
    let r = row(4);
    assert_eq!(r[0], export_kind::CAPSULE);
    let (p, q) = pose(r);
    let half = q * Vector3::new(0.0, r[9], 0.0);
    assert!((p - half - a).norm() < 1e-12 && (p + half - b).norm() < 1e-12);
    assert_eq!(r[8], 0.05);
    // The arrow: the tail plus its length along local y is the tip; the material follows.
    let r = row(5);
    assert_eq!(r[0], export_kind::ARROW);
    let (p, q) = pose(r);
    assert!((p + q * Vector3::new(0.0, r[9], 0.0) - a).norm() < 1e-12);
    assert_eq!(&r[11..], &[0.1, 0.2, 0.3, 0.5]);
    // Straight down (antiparallel to y) still gets a rotation.
    let (p, q) = pose(row(6));
    assert!(
        (p + q * Vector3::new(0.0, 0.5, 0.0) - (a - Vector3::new(0.0, 1.0, 0.0))).norm() < 1e-12
    );
    // The cylinder keeps its pose and stripe count.
    let r = row(0);
    let Shape::Cylinder { pose: c, .. } = s.primitives[0].shape else {
        unreachable!()
    };
    assert_eq!(r[0], export_kind::CYLINDER);
    assert!((pose(r).1.angle_to(&c.rotation)) < 1e-12 && r[10] == 8.0);
}

#[test]
fn a_scene_rebuilt_from_its_rows_renders_the_same_frame() {
    let mut s = planar_scene(0.3);
    ghost(&mut s, 0.4);
    s.arrow(
        Point3::new(-0.8, 1.2, 0.0),
        Point3::new(-0.1, 1.2, 0.1),
        0.02,
        red(),
    );
    let mut rows = Vec::new();
    s.export(&mut rows);
    let mut back = Scene::new(Vector3::y());
    for row in rows.chunks(EXPORT_ROW) {
        let p = Primitive::from_row(row).unwrap();
        back.push(p.shape, p.material);
    }
    let cam = Camera::three_quarter(Point3::new(0.0, 0.7, 0.0), 3.0, &WorldFrame::y_up()).unwrap();
    let mut r = Renderer::new(W, H).unwrap();
    let a = r.render(&s, &cam).unwrap().to_vec();
    let b = r.render(&back, &cam).unwrap();
    // Poses go through a quaternion and back: a few pixels on silhouettes may flip, no more.
    let differ = a.chunks(3).zip(b.chunks(3)).filter(|(x, y)| x != y).count();
    assert!(differ < 10, "{differ} pixels differ");
    let mut bad = rows[..EXPORT_ROW].to_vec();
    bad[0] = 7.0;
    assert!(Primitive::from_row(&bad)
        .unwrap_err()
        .to_string()
        .contains("row[0]"));
    bad[0] = 0.0;
    bad[4] = 2.0;
    assert!(Primitive::from_row(&bad)
        .unwrap_err()
        .to_string()
        .contains("unit quaternion"));
    assert!(Primitive::from_row(&bad[..3]).is_err());
}
