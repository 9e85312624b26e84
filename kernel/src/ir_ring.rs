//! The foot-bot's IR proximity ring (sensing "ir"): what its rays see at
//! one instant, and where they point.
//!
//! `n` sensors sit on the body surface at fixed angles from the heading,
//! `(k + 1/2) 2 pi / n` (the foot-bot's 24 at 7.5 + 15 k degrees). Each casts
//! a ray from the surface `range` long; a ray is lit when it meets another
//! robot's body or a wall (the reference's sensor reads `exp(-distance)`
//! while something is within range, 0 otherwise). The sensors within
//! `front_cone` of the heading form the front cone: while the robot drives,
//! a lit front ray starts a manoeuvre (`controller`); every lit ray, front
//! or not, constrains the new heading (`heading::FreeSet`).
//!
//! When a ray *will* first meet something is a time-of-impact question and
//! lives in `geometry` (moving disc against a ray segment, rotating ray
//! against a disc or a wall); this module only knows the ring's layout and
//! answers instant queries, with the same segment-disc test the predictions
//! use, so the two cannot disagree by more than rounding (a tolerance of
//! `world::CONTACT_TOL` on the instant test absorbs that).

use crate::config::Config;
use crate::geometry::{
    box_entry, point_segment_distance, ray_box, rays_bounding_box, segment_meets_box,
    wall_distance, Vec2, WALL_NORMALS,
};
use crate::heading::{unit, wrap};
use crate::world::CONTACT_TOL;
use nalgebra::Rotation2;
use std::f64::consts::TAU;

/// The ring's layout.
#[derive(Clone, Debug)]
pub struct Ring {
    /// Each sensor's angle from the heading, in `(-pi, pi]`, and its unit
    /// vector in the body frame (rays in the world are these rotated by the
    /// heading: one sine and cosine per robot, not per ray).
    pub angles: Vec<f64>,
    dirs: Vec<Vec2>,
    /// Indices of the front-cone sensors (`|angle| < front_cone`).
    pub front: Vec<usize>,
    /// Where a ray starts and ends, from the robot's centre: the body
    /// radius, and the body radius plus the range.
    pub s0: f64,
    pub s1: f64,
    /// Radius of the bodies the rays meet.
    pub body: f64,
    /// The box (heading frame) holding every front ray's box
    /// (`geometry::rays_bounding_box`): a body that never enters it is
    /// met by no front ray, whatever the heading.
    pub front_box: ((f64, f64), f64),
    /// The box about one ray in its own frame (`geometry::ray_box`): the
    /// predictor's per-ray gate ([`Ring::ray_box_entry`]).
    ray_box: ((f64, f64), f64),
}

/// What one ray sees: the distance from the sensor to the first thing on
/// it, and which robot that is (`None`: a wall).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub sensor: usize,
    pub distance: f64,
    pub robot: Option<usize>,
}

/// A reading: one hit per lit sensor, on the stack for the foot-bot's 24
/// (a reading is taken at every manoeuvre, so it does not allocate).
pub type Hits = smallvec::SmallVec<[Hit; 24]>;

impl Ring {
    pub fn new(cfg: &Config) -> Self {
        let n = cfg.ir_sensors.max(1) as usize;
        let cone = cfg.ir_front_cone_deg.to_radians();
        let angles: Vec<f64> = (0..n)
            .map(|k| {
                let a = wrap((k as f64 + 0.5) * TAU / n as f64);
                // wrap gives [-pi, pi); a sensor exactly behind reads +pi.
                if a == -std::f64::consts::PI {
                    -a
                } else {
                    a
                }
            })
            .collect();
        let front: Vec<usize> = (0..n).filter(|&k| angles[k].abs() < cone).collect();
        let dirs: Vec<Vec2> = angles.iter().map(|&a| unit(a)).collect();
        let (s0, s1, body) = (
            cfg.robot_radius,
            cfg.robot_radius + cfg.ir_range,
            cfg.robot_radius,
        );
        let front_dirs: Vec<Vec2> = front.iter().map(|&k| dirs[k]).collect();
        Ring {
            angles,
            dirs,
            front_box: rays_bounding_box(&front_dirs, s0, s1, body),
            ray_box: ray_box(s0, s1, body),
            front,
            s0,
            s1,
            body,
        }
    }

    /// When a body moving as `q + w t` relative to the robot, in the
    /// robot's heading frame (`rot^T` of the world's), enters the box about
    /// ray `k` (`geometry::ray_box`): a lower bound on when it meets that
    /// ray's capsule, for gating. The frame differs from the world's by the
    /// rotation's rounding (~1e-16), which the box's margin (a relative
    /// 1e-7 of the radius) far exceeds.
    #[inline]
    pub fn ray_box_entry(&self, k: usize, q: Vec2, w: Vec2) -> Option<f64> {
        let d = self.dirs[k];
        // Into the ray's frame: x along the ray, y along its normal.
        let to_ray = |v: Vec2| Vec2::new(v.x * d.x + v.y * d.y, v.y * d.x - v.x * d.y);
        let (along, half) = self.ray_box;
        box_entry(to_ray(q), to_ray(w), along, half)
    }

    /// Whether a body moving from `from` to `to` relative to the robot, in
    /// its heading frame, enters the box about ray `k` on the way: the
    /// gate of [`Ring::ray_box_entry`] over a finite window, without its
    /// divisions (`geometry::segment_meets_box`).
    #[inline]
    pub fn ray_box_met(&self, k: usize, from: Vec2, to: Vec2) -> bool {
        let d = self.dirs[k];
        let (along, half) = self.ray_box;
        // Across the ray first: most rays of a pair are passed wide of,
        // and that needs only the normal's two products.
        let across = |v: Vec2| v.y * d.x - v.x * d.y;
        let (a, b) = (across(from), across(to));
        if a > half && b > half || a < -half && b < -half {
            return false;
        }
        let on = |v: Vec2| v.x * d.x + v.y * d.y;
        segment_meets_box(Vec2::new(on(from), a), Vec2::new(on(to), b), along, half)
    }

    /// Ray `k`'s direction in the world, for a robot turned by `rot`
    /// (`Rotation2::new(heading)`).
    #[inline]
    pub fn dir(&self, k: usize, rot: &Rotation2<f64>) -> Vec2 {
        rot * self.dirs[k]
    }

    /// Ray `k`'s segment, relative to the robot's centre.
    #[inline]
    pub fn segment(&self, k: usize, rot: &Rotation2<f64>) -> (Vec2, Vec2) {
        self.segment_along(self.dir(k, rot))
    }

    /// The segment of the ray of world direction `u`, relative to the
    /// robot's centre.
    #[inline]
    pub fn segment_along(&self, u: Vec2) -> (Vec2, Vec2) {
        (u * self.s0, u * self.s1)
    }

    /// The largest centre-to-centre distance at which a ray can meet a body.
    pub fn reach(&self) -> f64 {
        self.s1 + self.body
    }

    /// Distance along the ray of direction `u` (robot at `p`) to a body
    /// centred at `c`, if the ray meets it.
    pub fn ray_disc(&self, u: Vec2, p: Vec2, c: Vec2) -> Option<f64> {
        self.ray_disc_at(u, p, c, c - p)
    }

    /// [`Ring::ray_disc`] with the centre's offset `d = c - p` given (a
    /// reading tests each body against every ray).
    #[inline]
    fn ray_disc_at(&self, u: Vec2, p: Vec2, c: Vec2, d: Vec2) -> Option<f64> {
        // A centre off the ray's band (beyond a body radius of its line, or
        // of its extent along it) cannot meet it: two dot products spare the
        // distance's square root, with a margin far above rounding so no
        // answer changes.
        let band = self.body + CONTACT_TOL + 1e-9;
        let along = d.dot(&u);
        let off = d.dot(&Vec2::new(-u.y, u.x)).abs();
        if off > band || along < self.s0 - band || along > self.s1 + band {
            return None;
        }
        let (a, b) = self.segment_along(u);
        if point_segment_distance(d, a, b) > self.body + CONTACT_TOL {
            return None;
        }
        let w = c - (p + a);
        let proj = w.dot(&u);
        let cc = w.norm_squared() - self.body * self.body;
        if cc <= 0.0 {
            return Some(0.0);
        }
        let disc = (proj * proj - cc).max(0.0);
        Some((proj - disc.sqrt()).clamp(0.0, self.s1 - self.s0))
    }

    /// Distance along the ray of direction `u` to wall `w` of an arena of
    /// `side`, if it meets it.
    pub fn ray_wall(&self, u: Vec2, p: Vec2, w: usize, side: f64) -> Option<f64> {
        let n = Vec2::from(WALL_NORMALS[w]);
        let toward = -u.dot(&n);
        if toward <= 0.0 {
            return None;
        }
        let d = wall_distance(w, side, p) - self.s0 * toward;
        let s = d / toward;
        (s <= self.s1 - self.s0 + CONTACT_TOL).then(|| s.max(0.0))
    }

    /// The outward normal's direction of wall `w`.
    pub fn wall_direction(w: usize) -> f64 {
        let n = Vec2::from(WALL_NORMALS[w]);
        (-n.y).atan2(-n.x)
    }

    /// Every lit sensor of a robot at `p` with heading `h`, against the
    /// bodies at `others` (`(id, centre)`, any order) and the walls: for each
    /// sensor the nearest hit, a robot winning a tie against a wall and the
    /// lower id winning a tie between robots.
    pub fn read(&self, p: Vec2, h: f64, others: &[(usize, Vec2)], side: f64) -> Hits {
        self.read_turned(p, &Rotation2::new(h), others, side)
    }

    /// [`Ring::read`] for a robot turned by `rot` (`Rotation2::new(h)`).
    pub fn read_turned(
        &self,
        p: Vec2,
        rot: &Rotation2<f64>,
        others: &[(usize, Vec2)],
        side: f64,
    ) -> Hits {
        let mut hits = Hits::new();
        self.read_into(p, rot, others, side, &mut hits);
        hits
    }

    /// [`Ring::read_turned`] into `hits` (cleared first): a reading is
    /// some 800 bytes on the stack, and returned by value it was copied
    /// out (a `memcpy` per reading, in each function it passed through).
    pub fn read_into(
        &self,
        p: Vec2,
        rot: &Rotation2<f64>,
        others: &[(usize, Vec2)],
        side: f64,
        hits: &mut Hits,
    ) {
        hits.clear();
        // A ray meets a wall only within `s1` of the centre (`ray_wall`):
        // the walls further away are left out, with a margin far above
        // rounding, so no reading changes.
        let mut walls = [0usize; 4];
        let mut n_walls = 0;
        for w in 0..4 {
            if wall_distance(w, side, p) <= self.s1 + CONTACT_TOL + 1e-9 {
                walls[n_walls] = w;
                n_walls += 1;
            }
        }
        if others.is_empty() && n_walls == 0 {
            return;
        }
        // Extended in place: `collect` built the vector and then moved it.
        let mut offsets = smallvec::SmallVec::<[Vec2; 16]>::new();
        offsets.extend(others.iter().map(|&(_, c)| c - p));
        // One slice for every ray (a `SmallVec` finds its buffer anew at
        // each use).
        let offsets = offsets.as_slice();
        for k in 0..self.angles.len() {
            let u = self.dir(k, rot);
            let mut best: Option<Hit> = None;
            let mut offer = |distance: f64, robot: Option<usize>| {
                let better = match best {
                    None => true,
                    Some(b) => {
                        distance < b.distance
                            || distance == b.distance
                                && match (robot, b.robot) {
                                    (Some(x), Some(y)) => x < y,
                                    (Some(_), None) => true,
                                    _ => false,
                                }
                    }
                };
                if better {
                    best = Some(Hit {
                        sensor: k,
                        distance,
                        robot,
                    });
                }
            };
            for (&(j, c), &d) in others.iter().zip(offsets) {
                if let Some(d) = self.ray_disc_at(u, p, c, d) {
                    offer(d, Some(j));
                }
            }
            for &w in &walls[..n_walls] {
                if let Some(d) = self.ray_wall(u, p, w, side) {
                    offer(d, None);
                }
            }
            if let Some(hit) = best {
                hits.push(hit);
            }
        }
    }

    /// Whether sensor `k` is in the front cone.
    pub fn is_front(&self, k: usize) -> bool {
        self.front.binary_search(&k).is_ok()
    }

    /// The largest reach of the front rays toward a wall whose outward
    /// normal is `n_out`, for a robot turned by `rot`: the ray tips' furthest extent
    /// along `n_out` (0 if no front ray points toward it).
    pub fn front_extent(&self, rot: &Rotation2<f64>, n_out: Vec2) -> f64 {
        self.front
            .iter()
            .map(|&k| self.s1 * self.dir(k, rot).dot(&n_out))
            .fold(0.0, f64::max)
    }
}

/// What a foot-bot IR sensor reads for an obstacle `d` metres away (ARGoS's
/// `CFootBotProximityDefaultSensor`): 1 within 0.009889556 m, else
/// `0.0100527 / (d + 0.000163144)` (about 0.1 at the 0.1 m range).
pub fn foot_bot_reading(d: f64) -> f64 {
    if d < 0.009889556 {
        1.0
    } else {
        0.0100527 / (d + 0.000163144)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring() -> Ring {
        Ring::new(&Config::default())
    }

    #[test]
    fn foot_bot_layout() {
        let r = ring();
        assert_eq!(r.angles.len(), 24);
        assert!((r.angles[0] - 7.5f64.to_radians()).abs() < 1e-12);
        // The 10 sensors within 70 degrees: +-7.5 ... +-67.5.
        assert_eq!(r.front.len(), 10);
        assert!((r.reach() - 0.27).abs() < 1e-12);
    }

    /// The ring-frame gates hold what they gate, whatever the heading: on
    /// random lines and on lines grazing a front ray's capsule (an end disc
    /// or a side of its slab, to within 1e-12), a ray's capsule is met no
    /// earlier than its box in the ring's frame (entered, too, by the path
    /// up to the capsule's entry), and that box no earlier than the front
    /// box.
    #[test]
    fn ring_frame_boxes_hold_the_capsules() {
        use crate::geometry::{box_entry, capsule_span};
        use rand::{Rng, SeedableRng};
        let r = ring();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let mut met = 0;
        for k in 0..200_000 {
            let rot = Rotation2::new(rng.random_range(-3.2..3.2));
            let j = rng.random_range(0..r.front.len());
            let u = r.dir(r.front[j], &rot);
            let w = Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let q = if k % 2 == 0 {
                Vec2::new(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6))
            } else {
                let end = if rng.random_bool(0.5) { r.s0 } else { r.s1 };
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let dir = w.normalize();
                let off =
                    Vec2::new(-dir.y, dir.x) * side * (r.body + rng.random_range(-1e-12..1e-12));
                let along = if k % 4 == 1 {
                    0.0
                } else {
                    rng.random_range(0.0..1.0)
                };
                u * (end + along * (r.s1 - r.s0)) + off - w * rng.random_range(0.1..100.0)
            };
            let (s, e) = r.segment_along(u);
            let Some(c) = capsule_span(q, w, s, e, r.body) else {
                continue;
            };
            met += 1;
            let (qr, wr) = (
                rot.inverse_transform_vector(&q),
                rot.inverse_transform_vector(&w),
            );
            let b = r.ray_box_entry(r.front[j], qr, wr);
            let b = b.unwrap_or_else(|| panic!("ray box missed: q {q:?} w {w:?} u {u:?}"));
            assert!(b <= c.start, "box {b} after capsule {c:?}");
            // The same gate over the window up to the capsule's entry, as
            // the predictor widens it.
            let to = qr + wr * (c.start.max(0.0) * (1.0 + 1e-9));
            assert!(
                r.ray_box_met(r.front[j], qr, to),
                "segment gate missed {c:?}"
            );
            let (along, half) = r.front_box;
            let f = box_entry(qr, wr, along, half).expect("front box missed");
            assert!(f <= b, "front box {f} after ray box {b}");
        }
        assert!(met > 10_000, "only {met} lines met a capsule");
    }

    #[test]
    fn a_body_ahead_lights_the_front_and_a_wall_too() {
        let r = ring();
        let p = Vec2::new(1.0, 1.0);
        // A body 0.25 m straight ahead (gap 0.08 m): the two central rays see it.
        let hits = r.read(p, 0.0, &[(3, Vec2::new(1.25, 1.0))], 4.0);
        let front: Vec<_> = hits.iter().filter(|h| r.is_front(h.sensor)).collect();
        assert!(!front.is_empty() && front.iter().all(|h| h.robot == Some(3)));
        let d = front
            .iter()
            .map(|h| h.distance)
            .fold(f64::INFINITY, f64::min);
        // The ray from the sensor at 7.5 degrees, (r cos a, r sin a) along
        // (cos a, sin a), meets the disc at (0.25, 0) of radius r where
        // |p + t u - c| = r: t = -b - sqrt(b^2 - c'), computed by hand.
        let (a, rr) = (7.5f64.to_radians(), 0.085);
        let (fx, fy) = (rr * a.cos() - 0.25, rr * a.sin());
        let b = fx * a.cos() + fy * a.sin();
        let want = -b - (b * b - (fx * fx + fy * fy - rr * rr)).sqrt();
        assert!((d - want).abs() < 1e-9, "{d} against {want}");
        // Facing the wall x = 0 from 0.15 m: ray tips reach 0.185 m.
        let hits = r.read(Vec2::new(0.15, 2.0), std::f64::consts::PI, &[], 4.0);
        assert!(hits
            .iter()
            .any(|h| r.is_front(h.sensor) && h.robot.is_none()));
        // Nothing within range: nothing lit.
        assert!(r.read(p, 0.0, &[(3, Vec2::new(1.3, 1.0))], 4.0).is_empty());
    }
}
