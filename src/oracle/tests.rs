//! Unit tests of the oracle: the mask oracle against the tables of docs/design.md §3 and §5, hiding
//! by the body and cutting by the frame.

use std::f64::consts::PI;

use super::*;
use crate::quantize::{BallDistance, Quantizer, StateConfig};

fn q(attention: bool) -> Quantizer {
    Quantizer::new(&StateConfig::default(), attention).unwrap()
}

#[test]
fn oracle_matches_the_spec_table_and_orientation() {
    let scene = Scene::default();
    let pose = Pose::new(0.0, 1000.0, PI / 2.0); // facing +y, away from the goal
    // Ball 1 m ahead: docs/design.md §3 table puts its centre at 103.5 px; the mask
    // centroid lies within 1.4 px of that (docs/design.md §5), straight up (θ = 0,
    // the mask is mirror-symmetric about the image's vertical axis).
    let f = mask_features(&scene, &pose, Vector2::new(0.0, 2000.0), 10.0).unwrap();
    let b = f.ball.unwrap();
    assert!((b.r_px - 103.5).abs() < 1.4, "{b:?}");
    assert!(b.theta_rad.abs() < 1e-9);
    // Goal behind (θ = π); its nearest blue pixels are at the inside
    // bottom of a side wall at the mouth, the post base (±750, 0, 0):
    // within a pixel of its projection.
    let g = f.goal.unwrap();
    assert!((g.theta_rad.abs() - PI).abs() < 1e-9);
    let cam = scene.camera_at(10.0).unwrap();
    let post = cam.project_world(&pose, nalgebra::Vector3::new(750.0, 0.0, 0.0)).unwrap();
    assert!((g.r_px - post.r_px).abs() < 1.0, "{g:?} vs {}", post.r_px);
    // Ball 2 m to the left: centre at 113.6 px, θ = +90°.
    let f = mask_features(&scene, &pose, Vector2::new(-2000.0, 1000.0), 10.0).unwrap();
    let b = f.ball.unwrap();
    assert!((b.r_px - 113.6).abs() < 1.4 && (b.theta_rad - PI / 2.0).abs() < 0.01, "{b:?}");
    let q = q(false);
    let st = q.classify(&f, None);
    assert_eq!(st.ball.unwrap().sector, 2);
    assert_eq!(st.ball.unwrap().distance.unwrap().0, BallDistance::Far);
    assert_eq!(st.goal.unwrap().sector, 4);
}

#[test]
fn oracle_hides_and_frames() {
    let scene = Scene::default();
    let pose = Pose::new(0.0, 1000.0, 0.0);
    // A ball touching the body is partly hidden by it: its lower part is
    // cut off, so its centroid sits farther out than the centre's image
    // (docs/design.md §5: 5–17 px); without the body the centroid of this near ball
    // is off by under 2.5 px (docs/design.md §5 measured ~1.4 px at 500 mm).
    let cam = scene.camera_at(10.0).unwrap();
    let centre = cam.project_world(&pose, nalgebra::Vector3::new(300.0, 1000.0, 100.0)).unwrap();
    let f = mask_features(&scene, &pose, Vector2::new(300.0, 1000.0), 10.0).unwrap();
    let hidden = f.ball.unwrap().r_px - centre.r_px;
    let mut flat = scene.clone();
    flat.robot.height_mm = 1.0;
    let f = mask_features(&flat, &pose, Vector2::new(300.0, 1000.0), 10.0).unwrap();
    let open = f.ball.unwrap().r_px - centre.r_px;
    assert!(hidden > 5.0 && open.abs() < 2.5, "offset hidden {hidden:.2} px, open {open:.2} px");
    // At f = 40 mm a ball 2 m away lands at ≈ 454 px: out of the frame.
    let f = mask_features(&scene, &pose, Vector2::new(0.0, 3000.0), 40.0).unwrap();
    assert!(f.ball.is_none());
    assert!(mask_features(&scene, &pose, Vector2::new(0.0, 3000.0), 41.0).is_err());
}
