//! A campus road network and a robot driving it: a jittered grid of junctions with some
//! roads missing, routes that never turn back at a junction unless they must, corners
//! rounded to a few metres, and a speed that varies slowly around 1.5 m/s.

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::path::Path2;
use crate::geometry::Pose;
use crate::sweep::UnionFind;

/// Junctions, the roads between them, and zones where tracking is hard.
#[derive(Debug, Clone)]
pub struct RoadNetwork {
    /// Junction positions, metres.
    pub nodes: Vec<[f64; 2]>,
    /// Roads as pairs of junctions.
    pub edges: Vec<(usize, usize)>,
    /// Neighbours of each junction.
    pub neighbours: Vec<Vec<usize>>,
    /// Circles (centre, radius) where tracking is lost more often (glass, foliage, dark).
    pub hard_zones: Vec<([f64; 2], f64)>,
}

/// A 12 x 8 grid of junctions 90 m apart (jittered by up to 8 m), a quarter of the roads
/// removed while keeping the network connected, and three hard zones.
pub fn campus<R: Rng>(rng: &mut R) -> RoadNetwork {
    let (nx, ny, spacing) = (12usize, 8usize, 90.0);
    let nodes: Vec<[f64; 2]> = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .map(|(i, j)| {
            [
                i as f64 * spacing + rng.gen_range(-8.0..8.0),
                j as f64 * spacing + rng.gen_range(-8.0..8.0),
            ]
        })
        .collect();
    let mut candidates = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            if i + 1 < nx {
                candidates.push((k, k + 1));
            }
            if j + 1 < ny {
                candidates.push((k, k + nx));
            }
        }
    }
    // Keep a random spanning tree, then add back three quarters of the other roads.
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.gen_range(0..=i));
    }
    let mut uf = UnionFind::new(nodes.len());
    let mut edges = Vec::new();
    let mut rest = Vec::new();
    for &e in &order {
        let (a, b) = candidates[e];
        if uf.union(a, b).is_some() {
            edges.push((a, b));
        } else {
            rest.push((a, b));
        }
    }
    for e in rest {
        if rng.gen_bool(0.75) {
            edges.push(e);
        }
    }
    edges.sort_unstable();
    let mut neighbours = vec![Vec::new(); nodes.len()];
    for &(a, b) in &edges {
        neighbours[a].push(b);
        neighbours[b].push(a);
    }
    let hard_zones = (0..3)
        .map(|_| {
            let n = nodes[rng.gen_range(0..nodes.len())];
            (
                [
                    n[0] + rng.gen_range(-20.0..20.0),
                    n[1] + rng.gen_range(-20.0..20.0),
                ],
                25.0,
            )
        })
        .collect();
    RoadNetwork {
        nodes,
        edges,
        neighbours,
        hard_zones,
    }
}

/// Replaces each interior corner of a polyline by a quadratic curve through points
/// `radius` before and after it.
fn round_corners(points: &[[f64; 2]], radius: f64) -> Vec<[f64; 2]> {
    if points.len() < 3 {
        return points.to_vec();
    }
    let mut out = vec![points[0]];
    for w in points.windows(3) {
        let (a, v, b) = (w[0], w[1], w[2]);
        let la = ((v[0] - a[0]).powi(2) + (v[1] - a[1]).powi(2)).sqrt();
        let lb = ((b[0] - v[0]).powi(2) + (b[1] - v[1]).powi(2)).sqrt();
        let r = radius.min(la / 2.0).min(lb / 2.0);
        let p = [v[0] - (v[0] - a[0]) * r / la, v[1] - (v[1] - a[1]) * r / la];
        let q = [v[0] + (b[0] - v[0]) * r / lb, v[1] + (b[1] - v[1]) * r / lb];
        for k in 0..=8 {
            let t = k as f64 / 8.0;
            let u = 1.0 - t;
            out.push([
                u * u * p[0] + 2.0 * u * t * v[0] + t * t * q[0],
                u * u * p[1] + 2.0 * u * t * v[1] + t * t * q[1],
            ]);
        }
    }
    out.push(*points.last().expect("non-empty"));
    out.dedup();
    out
}

/// Drives the network for `duration` seconds at `fps`, starting at time `start`: the
/// ground-plane path and the ground-truth pose (z up, small roll and pitch) of every image.
pub fn drive<R: Rng>(
    net: &RoadNetwork,
    rng: &mut R,
    duration: f64,
    fps: f64,
    start: f64,
) -> (Path2, Vec<Pose>) {
    let mean_speed = 1.5;
    let needed = duration * mean_speed * 1.4 + 100.0;
    let mut route = vec![rng.gen_range(0..net.nodes.len())];
    let mut length = 0.0;
    while length < needed {
        let here = *route.last().expect("non-empty");
        let back = (route.len() >= 2).then(|| route[route.len() - 2]);
        let options: Vec<usize> = net.neighbours[here]
            .iter()
            .copied()
            .filter(|&n| Some(n) != back)
            .collect();
        let next = if options.is_empty() {
            back.expect("a connected network has a neighbour")
        } else {
            options[rng.gen_range(0..options.len())]
        };
        let (a, b) = (net.nodes[here], net.nodes[next]);
        length += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        route.push(next);
    }
    let poly = round_corners(
        &route.iter().map(|&n| net.nodes[n]).collect::<Vec<_>>(),
        6.0,
    );
    let mut cum = vec![0.0];
    for w in poly.windows(2) {
        let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        cum.push(cum.last().expect("non-empty") + d);
    }
    let frames = (duration * fps).round() as usize;
    let dt = 1.0 / fps;
    let phase = rng.gen_range(0.0..std::f64::consts::TAU);
    let tilt = Normal::new(0.0, 0.01).expect("valid normal");
    let mut s = 0.0;
    let mut path = Path2::default();
    let mut gt = Vec::with_capacity(frames);
    let mut seg = 0;
    for k in 0..frames {
        let t = k as f64 * dt;
        while seg + 2 < cum.len() && cum[seg + 1] < s {
            seg += 1;
        }
        let (a, b) = (poly[seg], poly[seg + 1]);
        let len = (cum[seg + 1] - cum[seg]).max(1e-9);
        let f = ((s - cum[seg]) / len).clamp(0.0, 1.0);
        let xy = [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f];
        let heading = (b[1] - a[1]).atan2(b[0] - a[0]);
        path.times.push(start + t);
        path.xy.push(xy);
        path.heading.push(heading);
        let rotation =
            UnitQuaternion::from_euler_angles(tilt.sample(rng), tilt.sample(rng), heading);
        gt.push(Pose {
            translation: Vector3::new(xy[0], xy[1], 0.0),
            rotation,
        });
        let speed = mean_speed * (1.0 + 0.25 * (std::f64::consts::TAU * t / 150.0 + phase).sin());
        s += speed * dt;
    }
    (path, gt)
}
