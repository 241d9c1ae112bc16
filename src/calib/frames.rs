//! The exported models' frames and pixel-centre convention (see the module doc of [`super`]).

use nalgebra::Vector3;

use crate::geometry::Mirror;

/// A mirror-frame point (mm) in the Mei/OpenCV/Kalibr camera frame (mm,
/// origin at `F_m`): `(x, y, z) = (−Y, −X, −(Z − c))`.
pub fn mirror_to_camera(mirror: &Mirror, p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-p.y, -p.x, mirror.c() - p.z)
}

/// Inverse of [`mirror_to_camera`]: a camera-frame point (mm) in the mirror frame.
pub fn camera_to_mirror(mirror: &Mirror, q: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-q.y, -q.x, mirror.c() - q.z)
}

/// A mirror-frame point (mm) in the OCamCalib frame (mm, origin at `F_m`):
/// `(x, y, z) = (−X, −Y, Z − c)`.
pub fn mirror_to_ocam(mirror: &Mirror, p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-p.x, -p.y, p.z - mirror.c())
}

/// Inverse of [`mirror_to_ocam`].
pub fn ocam_to_mirror(mirror: &Mirror, q: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-q.x, -q.y, q.z + mirror.c())
}
