//! 2D rasterisation for the renderer: a float RGB canvas and anti-aliased fills of convex shapes.
//!
//! Every shape the side view produces is convex (a stadium, a circle, a convex polygon, a half-plane),
//! so one technique covers them all: evaluate the signed distance `d` (in pixels, negative inside) at
//! each pixel centre of the shape's bounding box and take the coverage `clamp(0.5 - d, 0, 1)`. That is a
//! one-pixel ramp across the edge, which is all anti-aliasing needs, and the same distance gives the
//! outline for free: the band `-outline < d < 0` is painted in the darker outline colour.
//!
//! Coordinates here are pixels: x to the right, y down, pixel (i, j) covers [i, i+1) × [j, j+1), so its
//! centre is (i + 0.5, j + 0.5).

use nalgebra::Vector2;

/// A linear RGB colour with channels in 0..=1 (kept as f32 so that many translucent layers blend
/// without the rounding a u8 buffer would add at each step).
pub(crate) type Rgb = [f32; 3];

/// Convert an 8-bit colour to the canvas's float colour.
pub(crate) fn rgb(c: [u8; 3]) -> Rgb {
    [c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0]
}

/// Scale a colour towards black (`factor` < 1) — used for outlines, ticks and far shapes.
pub(crate) fn darken(c: Rgb, factor: f32) -> Rgb {
    [c[0] * factor, c[1] * factor, c[2] * factor]
}

/// Move a colour towards white by `amount` (0 = unchanged, 1 = white) — used for near shapes.
pub(crate) fn lighten(c: Rgb, amount: f32) -> Rgb {
    [c[0] + (1.0 - c[0]) * amount, c[1] + (1.0 - c[1]) * amount, c[2] + (1.0 - c[2]) * amount]
}

/// The image being drawn, opaque, row-major with the top row first.
pub(crate) struct Canvas {
    pub width: usize,
    pub height: usize,
    rgb: Vec<Rgb>,
}

impl Canvas {
    /// A canvas filled with one colour.
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        Canvas { width, height, rgb: vec![background; width * height] }
    }

    /// Blend `color` over pixel (x, y) with opacity `alpha` (0..=1). Callers keep (x, y) inside.
    #[inline]
    fn blend(&mut self, x: usize, y: usize, color: Rgb, alpha: f32) {
        let p = &mut self.rgb[y * self.width + x];
        if alpha >= 1.0 {
            *p = color;
            return;
        }
        for k in 0..3 {
            p[k] += (color[k] - p[k]) * alpha;
        }
    }

    /// Blend `color` over the pixel rectangle [x0, x1) × [y0, y1), clipped to the canvas.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, color: Rgb, alpha: f32) {
        let (x0, x1) = (x0.max(0) as usize, x1.clamp(0, self.width as i64) as usize);
        let (y0, y1) = (y0.max(0) as usize, y1.clamp(0, self.height as i64) as usize);
        for y in y0..y1 {
            for x in x0..x1 {
                self.blend(x, y, color, alpha);
            }
        }
    }

    /// A vertical line `width` pixels wide centred on fractional x, from row y0 to y1 (exclusive).
    /// Each column gets opacity in proportion to how much of it the line covers, so a line that moves
    /// with the camera glides instead of jumping a whole pixel at a time.
    pub fn vline(&mut self, x: f64, width: f64, y0: i64, y1: i64, color: Rgb, alpha: f32) {
        let (left, right) = (x - width / 2.0, x + width / 2.0);
        for col in left.floor() as i64..right.ceil() as i64 {
            let covered = (right.min(col as f64 + 1.0) - left.max(col as f64)).clamp(0.0, 1.0);
            self.fill_rect(col, y0, col + 1, y1, color, alpha * covered as f32);
        }
    }

    /// Fill `shape` anti-aliased: `fill` inside, `outline` in a band `outline_px` wide along the
    /// edge, the whole at opacity `alpha`.
    pub fn fill_shape(&mut self, shape: &Shape2, fill: Rgb, outline: Rgb, alpha: f32, outline_px: f64) {
        let Some((x0, y0, x1, y1)) = shape.pixel_bounds(self.width, self.height) else {
            return;
        };
        for y in y0..y1 {
            let py = y as f64 + 0.5;
            for x in x0..x1 {
                let d = shape.distance(Vector2::new(x as f64 + 0.5, py));
                if d >= 0.5 {
                    continue; // wholly outside: the common case in a bounding box
                }
                if d <= -(outline_px + 0.5) {
                    // Wholly inside the fill: the common case for big shapes such as the ground.
                    self.blend(x, y, fill, alpha);
                    continue;
                }
                let outer = (0.5 - d).clamp(0.0, 1.0) as f32;
                let inner = (0.5 - (d + outline_px)).clamp(0.0, 1.0) as f32;
                // Mix fill and outline by how much of the pixel each covers, then blend the mix
                // by the total coverage.
                let mut c = [0.0; 3];
                for k in 0..3 {
                    c[k] = (fill[k] * inner + outline[k] * (outer - inner)) / outer;
                }
                self.blend(x, y, c, alpha * outer);
            }
        }
    }

    /// The image as 8-bit RGBA, fully opaque, row-major with the top row first.
    pub fn into_rgba(self) -> Vec<u8> {
        let mut out = vec![255u8; self.rgb.len() * 4];
        for (o, p) in out.chunks_exact_mut(4).zip(&self.rgb) {
            // Float-to-int `as` saturates, so this also clamps out-of-range values (and NaN to 0).
            o[0] = (p[0] * 255.0 + 0.5) as u8;
            o[1] = (p[1] * 255.0 + 0.5) as u8;
            o[2] = (p[2] * 255.0 + 0.5) as u8;
        }
        out
    }
}

/// One straight edge of a convex polygon, as the half-plane `normal · q <= offset` that keeps the
/// inside (`normal` is a unit vector pointing out of the polygon).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Edge {
    normal: Vector2<f64>,
    offset: f64,
}

/// A convex 2D shape in pixel coordinates, the projection of one 3D primitive.
#[derive(Clone, Debug)]
pub(crate) enum Shape2 {
    /// The points within `radius` of the segment a–b: a capsule's side view, or a circle when a == b.
    Stadium { a: Vector2<f64>, b: Vector2<f64>, radius: f64 },
    /// A convex polygon given by its edges, with the bounding box of its vertices.
    Polygon { edges: Vec<Edge>, min: Vector2<f64>, max: Vector2<f64> },
    /// The points with `normal · (q - point) <= 0`: the ground below a floor line.
    HalfPlane { point: Vector2<f64>, normal: Vector2<f64> },
}

impl Shape2 {
    /// The convex hull of `points` as a shape. Fewer than three distinct points (a box seen exactly
    /// edge-on, say) give a zero-radius stadium along the hull's extent: a faint hairline, not nothing.
    pub fn convex_hull(points: &[Vector2<f64>]) -> Shape2 {
        let hull = convex_hull(points);
        if hull.len() < 3 {
            let a = hull.first().copied().unwrap_or_else(Vector2::zeros);
            let b = hull.last().copied().unwrap_or(a);
            return Shape2::Stadium { a, b, radius: 0.0 };
        }
        let n = hull.len();
        let centroid = hull.iter().sum::<Vector2<f64>>() / n as f64;
        let mut edges = Vec::with_capacity(n);
        for i in 0..n {
            let (p, q) = (hull[i], hull[(i + 1) % n]);
            let dir = (q - p).normalize();
            let mut normal = Vector2::new(dir.y, -dir.x);
            // Orient outward by the centroid rather than trusting the winding: y-down pixel
            // coordinates flip what "counter-clockwise" means, and this cannot get it wrong.
            if normal.dot(&(centroid - p)) > 0.0 {
                normal = -normal;
            }
            edges.push(Edge { normal, offset: normal.dot(&p) });
        }
        let min = hull.iter().fold(hull[0], |m, p| m.inf(p));
        let max = hull.iter().fold(hull[0], |m, p| m.sup(p));
        Shape2::Polygon { edges, min, max }
    }

    /// Signed distance in pixels from `q` to the shape's edge, negative inside.
    ///
    /// For a polygon this is the largest distance past any edge line: exact inside and beside an
    /// edge, and a little short off a corner, which keeps corners (and their outlines) square,
    /// as a box's should be.
    #[inline]
    pub fn distance(&self, q: Vector2<f64>) -> f64 {
        match self {
            Shape2::Stadium { a, b, radius } => {
                let ab = b - a;
                let len2 = ab.norm_squared();
                let t = if len2 > 0.0 { ((q - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                (q - (a + ab * t)).norm() - radius
            }
            Shape2::Polygon { edges, .. } => {
                edges.iter().map(|e| e.normal.dot(&q) - e.offset).fold(f64::NEG_INFINITY, f64::max)
            }
            Shape2::HalfPlane { point, normal } => normal.dot(&(q - point)),
        }
    }

    /// The pixel rectangle [x0, x1) × [y0, y1) that can be touched (edge ramp and outline included),
    /// clipped to a width × height image; `None` when it misses the image.
    fn pixel_bounds(&self, width: usize, height: usize) -> Option<(usize, usize, usize, usize)> {
        let (min, max) = match self {
            Shape2::Stadium { a, b, radius } => {
                let r = Vector2::repeat(*radius);
                (a.inf(b) - r, a.sup(b) + r)
            }
            Shape2::Polygon { min, max, .. } => (*min, *max),
            Shape2::HalfPlane { .. } => (Vector2::zeros(), Vector2::new(width as f64, height as f64)),
        };
        // One pixel of margin for the anti-aliasing ramp, which reaches half a pixel past the edge.
        let x0 = (min.x - 1.0).floor().max(0.0);
        let y0 = (min.y - 1.0).floor().max(0.0);
        let x1 = (max.x + 1.0).ceil().min(width as f64);
        let y1 = (max.y + 1.0).ceil().min(height as f64);
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        Some((x0 as usize, y0 as usize, x1 as usize, y1 as usize))
    }
}

/// The convex hull of a point set (Andrew's monotone chain), without repeated or collinear points.
fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut pts: Vec<Vector2<f64>> = points.to_vec();
    pts.sort_by(|p, q| p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)));
    pts.dedup_by(|p, q| (*p - *q).norm_squared() < 1e-18);
    if pts.len() < 3 {
        return pts;
    }
    let mut lower = Vec::with_capacity(pts.len());
    for &p in &pts {
        push_keeping_convex(&mut lower, p);
    }
    let mut upper = Vec::with_capacity(pts.len());
    for &p in pts.iter().rev() {
        push_keeping_convex(&mut upper, p);
    }
    // Each chain ends where the other begins: drop those ends before joining.
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Append `p` to a hull chain, first dropping the points that would make the chain turn back
/// (or run straight on: collinear points add nothing to a hull).
fn push_keeping_convex(chain: &mut Vec<Vector2<f64>>, p: Vector2<f64>) {
    while let [.., a, b] = chain[..] {
        // z of the cross product (b - a) × (p - a): positive for a turn one way, negative the other.
        let turn = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
        if turn > 0.0 {
            break;
        }
        chain.pop();
    }
    chain.push(p);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn hull_of_a_square_with_inner_and_collinear_points_is_its_four_corners() {
        let pts = [v(0., 0.), v(2., 0.), v(2., 2.), v(0., 2.), v(1., 1.), v(1., 0.), v(2., 2.)];
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4, "{hull:?}");
        for corner in [v(0., 0.), v(2., 0.), v(2., 2.), v(0., 2.)] {
            assert!(hull.contains(&corner), "{corner:?} missing from {hull:?}");
        }
    }

    #[test]
    fn polygon_distance_is_negative_inside_and_exact_beside_an_edge() {
        let square = Shape2::convex_hull(&[v(0., 0.), v(4., 0.), v(4., 4.), v(0., 4.)]);
        assert!((square.distance(v(2., 2.)) + 2.0).abs() < 1e-12);
        assert!((square.distance(v(2., 5.)) - 1.0).abs() < 1e-12);
        assert!((square.distance(v(-3., 1.)) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn stadium_distance_measures_from_the_segment() {
        let s = Shape2::Stadium { a: v(0., 0.), b: v(10., 0.), radius: 2.0 };
        assert!((s.distance(v(5., 0.)) + 2.0).abs() < 1e-12);
        assert!((s.distance(v(5., 3.)) - 1.0).abs() < 1e-12);
        assert!((s.distance(v(13., 0.)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_hull_becomes_a_hairline() {
        let s = Shape2::convex_hull(&[v(1., 1.), v(3., 1.), v(2., 1.)]);
        assert!(matches!(s, Shape2::Stadium { radius, .. } if radius == 0.0));
    }

    #[test]
    fn filled_shape_is_solid_inside_and_untouched_far_outside() {
        let mut canvas = Canvas::new(20, 20, [0.0; 3]);
        let disc = Shape2::Stadium { a: v(10., 10.), b: v(10., 10.), radius: 5.0 };
        canvas.fill_shape(&disc, [1.0, 0.0, 0.0], [0.5, 0.0, 0.0], 1.0, 1.0);
        let rgba = canvas.into_rgba();
        let at = |x: usize, y: usize| &rgba[(y * 20 + x) * 4..(y * 20 + x) * 4 + 4];
        assert_eq!(at(10, 10), &[255, 0, 0, 255]);
        assert_eq!(at(0, 0), &[0, 0, 0, 255]);
        // An edge pixel is partly covered: neither background nor full fill.
        let edge = at(10, 5)[0];
        assert!(edge > 0 && edge < 255, "edge pixel red = {edge}");
    }
}
