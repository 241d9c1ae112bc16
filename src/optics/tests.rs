//! The quadrics against their closed forms.

use super::*;

#[test]
fn the_quadrics_pass_through_their_vertex_with_their_shape() {
    // Sphere: z(ρ) = R − sqrt(R² − ρ²); cone: ρ / tan θ; paraboloid: ρ² / 2h.
    let s = Quadric::spherical(50.0, 30.0);
    assert!((s.height_at(30.0) - (50.0 - (2500.0f64 - 900.0).sqrt())).abs() < 1e-9);
    let c = Quadric::conic(30f64.to_radians(), 20.0);
    assert!((c.height_at(10.0) - 10.0 / 30f64.to_radians().tan()).abs() < 1e-9);
    let p = Quadric::parabolic(12.0, 20.0);
    assert!((p.height_at(6.0) - 36.0 / 24.0).abs() < 1e-12);
    // Hyperboloid: Z = b sqrt(1 + ρ²/a²) from its centre, b above it at the vertex.
    let h = Quadric::hyperbolic(233.3, 1135.7, 9.0);
    let want = 1135.7f64.sqrt() * (1.0 + 81.0 / 233.3f64).sqrt() - 1135.7f64.sqrt();
    assert!((h.height_at(9.0) - want).abs() < 1e-9);
    for q in [s, c, p, h] {
        assert_eq!(q.height_at(0.0).abs(), 0.0);
    }
}
