//! A pinhole camera: look-at, vertical field of view, and orbit presets that track a target.

use super::error::RenderError;
use nalgebra::{Point3, Unit, Vector3};

/// The world's up axis and the robot's forward axis (the direction the cylinder rolls), from which
/// the presets place the camera. `lateral = forward × up` is the cylinder axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldFrame {
    pub up: Unit<Vector3<f64>>,
    pub forward: Unit<Vector3<f64>>,
}

impl WorldFrame {
    /// y up, x forward (DeepMimic's convention); the side camera looks from +z.
    pub fn y_up() -> Self {
        WorldFrame {
            up: Vector3::y_axis(),
            forward: Vector3::x_axis(),
        }
    }

    /// z up, x forward; the side camera looks from −y.
    pub fn z_up() -> Self {
        WorldFrame {
            up: Vector3::z_axis(),
            forward: Vector3::x_axis(),
        }
    }

    pub fn lateral(&self) -> Vector3<f64> {
        self.forward.cross(&self.up)
    }
}

/// Preset viewpoints around the tracked target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Along the cylinder axis: the sagittal plane, rolling seen left to right.
    Side,
    /// From ahead of the robot, facing it.
    Front,
    /// Between side and front, from higher up.
    ThreeQuarter,
}

impl View {
    /// (azimuth from the lateral axis towards forward, elevation), radians.
    fn angles(self) -> (f64, f64) {
        match self {
            View::Side => (0.0, 8f64.to_radians()),
            View::Front => (90f64.to_radians(), 8f64.to_radians()),
            View::ThreeQuarter => (45f64.to_radians(), 22f64.to_radians()),
        }
    }

    /// Parses `"side"`, `"front"` or `"three_quarter"`.
    pub fn parse(name: &str) -> Result<View, RenderError> {
        match name {
            "side" => Ok(View::Side),
            "front" => Ok(View::Front),
            "three_quarter" => Ok(View::ThreeQuarter),
            other => Err(RenderError::param(
                "camera",
                format!("must be \"side\", \"front\" or \"three_quarter\", got {other:?}"),
            )),
        }
    }
}

/// A pinhole camera looking from `eye` at `target`, `up` fixing the roll.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Point3<f64>,
    pub target: Point3<f64>,
    pub up: Vector3<f64>,
    /// Vertical field of view, radians, in `(0, π)`.
    pub fovy: f64,
}

/// The camera's orthonormal basis: right, up and forward (the view direction).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Basis {
    pub right: Vector3<f64>,
    pub up: Vector3<f64>,
    pub forward: Vector3<f64>,
}

impl Camera {
    /// The default vertical field of view of the presets: 45°.
    pub const DEFAULT_FOVY: f64 = std::f64::consts::FRAC_PI_4;

    /// A camera at `eye` looking at `target`; errors if they coincide, `up` is parallel to the
    /// view direction, or `fovy` is outside `(0, π)`.
    pub fn look_at(
        eye: Point3<f64>,
        target: Point3<f64>,
        up: Vector3<f64>,
        fovy: f64,
    ) -> Result<Camera, RenderError> {
        let cam = Camera {
            eye,
            target,
            up,
            fovy,
        };
        cam.basis()?;
        Ok(cam)
    }

    /// A camera at `distance` from `target` in a preset direction of `frame`.
    pub fn preset(
        view: View,
        target: Point3<f64>,
        distance: f64,
        frame: &WorldFrame,
    ) -> Result<Camera, RenderError> {
        let (azimuth, elevation) = view.angles();
        Camera::orbit(
            target,
            distance,
            azimuth,
            elevation,
            frame,
            Self::DEFAULT_FOVY,
        )
    }

    /// The side preset: see [`View::Side`].
    pub fn side(
        target: Point3<f64>,
        distance: f64,
        frame: &WorldFrame,
    ) -> Result<Camera, RenderError> {
        Camera::preset(View::Side, target, distance, frame)
    }

    /// The front preset: see [`View::Front`].
    pub fn front(
        target: Point3<f64>,
        distance: f64,
        frame: &WorldFrame,
    ) -> Result<Camera, RenderError> {
        Camera::preset(View::Front, target, distance, frame)
    }

    /// The three-quarter preset: see [`View::ThreeQuarter`].
    pub fn three_quarter(
        target: Point3<f64>,
        distance: f64,
        frame: &WorldFrame,
    ) -> Result<Camera, RenderError> {
        Camera::preset(View::ThreeQuarter, target, distance, frame)
    }

    /// A camera on a sphere of `distance` about `target`: `azimuth` turns from the lateral axis
    /// towards forward, `elevation` raises the eye above the horizontal plane (radians).
    pub fn orbit(
        target: Point3<f64>,
        distance: f64,
        azimuth: f64,
        elevation: f64,
        frame: &WorldFrame,
        fovy: f64,
    ) -> Result<Camera, RenderError> {
        if !(distance.is_finite() && distance > 0.0) {
            return Err(RenderError::param(
                "distance",
                format!("must be finite and > 0, got {distance}"),
            ));
        }
        if elevation.is_nan() || elevation.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(RenderError::param(
                "elevation",
                format!("must be in (-pi/2, pi/2), got {elevation}"),
            ));
        }
        let horizontal =
            frame.lateral() * azimuth.cos() + frame.forward.into_inner() * azimuth.sin();
        let dir = horizontal * elevation.cos() + frame.up.into_inner() * elevation.sin();
        Camera::look_at(target + dir * distance, target, frame.up.into_inner(), fovy)
    }

    /// Moves the camera so it looks at `target` from the same offset: the tracking step.
    pub fn track(&mut self, target: Point3<f64>) {
        let offset = self.eye - self.target;
        self.target = target;
        self.eye = target + offset;
    }

    pub(crate) fn basis(&self) -> Result<Basis, RenderError> {
        let finite = self
            .eye
            .iter()
            .chain(self.target.iter())
            .chain(self.up.iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(RenderError::param(
                "camera",
                "eye, target and up must be finite",
            ));
        }
        if !(self.fovy > 0.0 && self.fovy < std::f64::consts::PI) {
            return Err(RenderError::param(
                "camera.fovy",
                format!("must be in (0, pi) radians, got {}", self.fovy),
            ));
        }
        let view = self.target - self.eye;
        let dist = view.norm();
        if dist < 1e-9 {
            return Err(RenderError::param("camera", "eye and target must differ"));
        }
        let forward = view / dist;
        let right = forward.cross(&self.up);
        let rn = right.norm();
        if rn < 1e-9 * self.up.norm().max(1e-300) || rn == 0.0 {
            return Err(RenderError::param(
                "camera.up",
                "must not be parallel to the view direction",
            ));
        }
        let right = right / rn;
        Ok(Basis {
            right,
            up: right.cross(&forward),
            forward,
        })
    }
}
