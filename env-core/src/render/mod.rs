//! CPU rendering of geta scenes for `render_mode="rgb_array"`: no OpenGL, EGL or GPU.
//!
//! A [`Scene`] lists shaded primitives (spheres, capsules, boxes, striped cylinders, arrows) over a
//! checkered [`Ground`] under a sky gradient; a [`Camera`] (look-at, or a [`View`] preset tracking
//! a target) looks at it; a [`Renderer`] ray-casts it into an owned `H × W × 3` `u8` buffer with a
//! z-buffer, Lambert + ambient shading and one blended layer of translucent primitives (the ghost
//! of a reference pose). Rays are cast exactly against each primitive, but only inside the
//! primitive's projected bounding rectangle.
//!
//! ```
//! use env_core::render::{Camera, Material, Renderer, Scene, WorldFrame};
//! use nalgebra::{Isometry3, Point3, Vector3};
//!
//! let frame = WorldFrame::y_up();
//! let mut scene = Scene::new(Vector3::y());
//! // A striped cylinder of radius 0.3 lying on the ground with its axis along z, and a ball on top.
//! let axis_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
//! let pose = Isometry3::translation(0.0, 0.3, 0.0) * axis_z;
//! scene.cylinder(pose, 0.3, 0.4, 8, Material::opaque([0.8, 0.5, 0.2]));
//! scene.sphere(Point3::new(0.0, 0.8, 0.0), 0.2, Material::opaque([0.2, 0.4, 0.9]));
//! let camera = Camera::side(Point3::new(0.0, 0.5, 0.0), 3.0, &frame).unwrap();
//! let mut renderer = Renderer::new(480, 480).unwrap();
//! let rgb = renderer.render(&scene, &camera).unwrap();
//! assert_eq!(rgb.len(), 480 * 480 * 3);
//! ```

mod camera;
mod error;
mod geom;
mod png;
mod renderer;
mod scene;
mod tiles;

pub use camera::{Camera, View, WorldFrame};
pub use error::{RenderError, MAX_SIDE};
pub use png::{encode_png, write_png};
pub use renderer::{PixelHit, Renderer};
pub use scene::{
    export_kind, Ground, Lighting, Material, Primitive, Rgb, Scene, Shape, EXPORT_ROW,
};

#[cfg(test)]
mod tests;
