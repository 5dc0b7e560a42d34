//! The robot in Foxglove's 3D panel: one `foxglove.SceneUpdate` ([`SCENE_TOPIC`]) holding the
//! robot's body and wheels at its pose, the reference path as a line, and the desired point D
//! and the look-ahead point D' as markers.
//!
//! Theory of operation. [`Scene::new`] samples one period of the scenario's reference
//! ([`outer_loop::trajectory::Trajectory::period_s`], [`PATH_POINTS`] points, a closed loop) and
//! derives the robot's shape from `[robot]`; [`Scene::update`] is a pure function of the log
//! time, the pose (x, y, θ) of the axle midpoint M and the points D and D'. Every update carries
//! all four entities, so the newest message alone draws the whole scene (what Foxglove shows
//! after a seek). Everything is in frame `world` with explicit poses, so the scene needs no
//! transform to be drawn; the entities never expire (`lifetime` unset) and are replaced by
//! the next update with the same ids.
//!
//! Geometry (SPEC §1, robot frame: x forward, y to the left, z up; all lengths m): the wheels
//! are cylinders of diameter 2r and width [`WHEEL_WIDTH_M`] centred at M ± b·ŷ, axis along ŷ;
//! the body is a box from the axle to past G (at a ahead of M), [`BODY_HEIGHT_M`] high, between
//! the wheels; an arrow from M along x̂ shows the heading.

use crate::proto::{fg, fg_timestamp, planar_pose, yaw, WORLD_FRAME};
use msgs::config::Config;
use outer_loop::trajectory::Trajectory;

/// Topic of the scene (`foxglove.SceneUpdate`).
pub const SCENE_TOPIC: &str = "/scene";
/// Scene updates are written at most at this rate, Hz (one per `⌈outer_hz / 50⌉` outer steps).
pub const SCENE_MAX_HZ: u32 = 50;
/// Points of the reference path line (one period, closed).
pub const PATH_POINTS: usize = 200;
/// Width of a wheel, m.
pub const WHEEL_WIDTH_M: f64 = 0.06;
/// Height of the body box, m.
pub const BODY_HEIGHT_M: f64 = 0.12;
/// Diameter of the D and D' markers, m.
pub const MARKER_DIAMETER_M: f64 = 0.08;
/// Thickness of the reference line, m.
pub const PATH_THICKNESS_M: f64 = 0.015;

/// Entity ids of an update.
pub const ROBOT_ENTITY: &str = "robot";
/// Entity id of the reference path.
pub const PATH_ENTITY: &str = "reference_path";
/// Entity id of the desired point D(t).
pub const DESIRED_ENTITY: &str = "desired_point";
/// Entity id of the look-ahead point D' (the point the position loop steers to).
pub const LOOKAHEAD_ENTITY: &str = "lookahead_point";

const BODY: fg::Color = rgba(0.25, 0.45, 0.85, 0.9);
const WHEEL: fg::Color = rgba(0.1, 0.1, 0.1, 1.0);
const HEADING: fg::Color = rgba(1.0, 1.0, 1.0, 1.0);
const PATH: fg::Color = rgba(0.6, 0.6, 0.6, 1.0);
const DESIRED: fg::Color = rgba(0.1, 0.8, 0.2, 1.0);
const LOOKAHEAD: fg::Color = rgba(1.0, 0.55, 0.0, 1.0);

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> fg::Color {
    fg::Color { r, g, b, a }
}

/// The robot's shape, from `[robot]` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotShape {
    /// M to the centre of mass G, along x̂.
    pub a: f64,
    /// Half the track width: the wheels' centres are at ±b along ŷ.
    pub b: f64,
    /// Wheel radius.
    pub r: f64,
}

/// What a scene is drawn from, in frame `world`.
#[derive(Debug, Clone)]
pub struct Scene {
    shape: RobotShape,
    path: Vec<fg::Point3>,
}

impl Scene {
    /// The scene of `cfg`'s scenario and robot.
    pub fn new(cfg: &Config) -> Scene {
        let traj = Trajectory::of(cfg);
        let period = traj.period_s().unwrap_or_else(|| cfg.duration_s());
        let path = (0..PATH_POINTS)
            .map(|i| {
                let p = traj.sample(period * i as f64 / PATH_POINTS as f64).p;
                fg::Point3 {
                    x: p[0],
                    y: p[1],
                    z: 0.0,
                }
            })
            .collect();
        Scene {
            shape: RobotShape {
                a: cfg.robot.a,
                b: cfg.robot.b,
                r: cfg.robot.r,
            },
            path,
        }
    }

    /// The robot's shape.
    pub fn shape(&self) -> RobotShape {
        self.shape
    }

    /// The scene at log time `ns`: the robot with M at `pose` = (x, y, θ), D at `desired`, D' at
    /// `lookahead`.
    pub fn update(
        &self,
        ns: u64,
        pose: [f64; 3],
        desired: [f64; 2],
        lookahead: [f64; 2],
    ) -> fg::SceneUpdate {
        let entity = |id: &str| fg::SceneEntity {
            timestamp: Some(fg_timestamp(ns)),
            frame_id: WORLD_FRAME.into(),
            id: id.into(),
            ..Default::default()
        };
        let mut robot = entity(ROBOT_ENTITY);
        robot.cubes = vec![self.body(pose)];
        robot.cylinders = [1.0, -1.0].map(|side| self.wheel(pose, side)).to_vec();
        robot.arrows = vec![fg::ArrowPrimitive {
            pose: Some(planar_pose(
                pose[0],
                pose[1],
                self.shape.r + BODY_HEIGHT_M / 2.0 + 0.01,
                pose[2],
            )),
            shaft_length: self.shape.a + self.shape.r,
            shaft_diameter: 0.02,
            head_length: 0.06,
            head_diameter: 0.05,
            color: Some(HEADING),
        }];
        let mut path = entity(PATH_ENTITY);
        path.lines = vec![fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineLoop as i32,
            pose: Some(planar_pose(0.0, 0.0, 0.0, 0.0)),
            thickness: PATH_THICKNESS_M,
            scale_invariant: false,
            points: self.path.clone(),
            color: Some(PATH),
            ..Default::default()
        }];
        let marker = |id: &str, p: [f64; 2], color: fg::Color, label: &str| {
            let mut e = entity(id);
            e.spheres = vec![fg::SpherePrimitive {
                pose: Some(planar_pose(p[0], p[1], MARKER_DIAMETER_M / 2.0, 0.0)),
                size: Some(fg::Vector3 {
                    x: MARKER_DIAMETER_M,
                    y: MARKER_DIAMETER_M,
                    z: MARKER_DIAMETER_M,
                }),
                color: Some(color),
            }];
            e.texts = vec![fg::TextPrimitive {
                pose: Some(planar_pose(p[0], p[1], 1.5 * MARKER_DIAMETER_M, 0.0)),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(color),
                text: label.into(),
            }];
            e
        };
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                robot,
                path,
                marker(DESIRED_ENTITY, desired, DESIRED, "D"),
                marker(LOOKAHEAD_ENTITY, lookahead, LOOKAHEAD, "D'"),
            ],
        }
    }

    /// The body box: from just behind the axle to past G, between the wheels.
    fn body(&self, pose: [f64; 3]) -> fg::CubePrimitive {
        let s = self.shape;
        let (back, front) = (-s.r, s.a + s.r);
        let length = front - back;
        let width = (2.0 * s.b - WHEEL_WIDTH_M).max(WHEEL_WIDTH_M);
        let [x, y] = robot_to_world(pose, [(front + back) / 2.0, 0.0]);
        fg::CubePrimitive {
            pose: Some(planar_pose(x, y, s.r, pose[2])),
            size: Some(fg::Vector3 {
                x: length,
                y: width,
                z: BODY_HEIGHT_M,
            }),
            color: Some(BODY),
        }
    }

    /// A wheel on `side` (+1 left, −1 right): centred at M + side·b·ŷ, axis along ŷ.
    fn wheel(&self, pose: [f64; 3], side: f64) -> fg::CylinderPrimitive {
        let s = self.shape;
        let [x, y] = robot_to_world(pose, [0.0, side * s.b]);
        fg::CylinderPrimitive {
            pose: Some(fg::Pose {
                position: Some(fg::Vector3 { x, y, z: s.r }),
                orientation: Some(axle_orientation(pose[2])),
            }),
            size: Some(fg::Vector3 {
                x: 2.0 * s.r,
                y: 2.0 * s.r,
                z: WHEEL_WIDTH_M,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(WHEEL),
        }
    }
}

/// The point `p` of the robot frame (x̂ forward, ŷ left, origin M) in the world.
pub fn robot_to_world(pose: [f64; 3], p: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]]
}

/// Heading θ, then a quarter turn about the robot's x̂: a cylinder's axis (its local ẑ) lies
/// along the axle. The product yaw(θ) ⊗ rot_x(π/2), with yaw's x = y = 0.
fn axle_orientation(theta: f64) -> fg::Quaternion {
    let q = yaw(theta);
    let h = std::f64::consts::FRAC_1_SQRT_2;
    fg::Quaternion {
        x: q.w * h,
        y: q.z * h,
        z: q.z * h,
        w: q.w * h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotates v by the unit quaternion q (q v q*).
    fn rotate(q: &fg::Quaternion, v: [f64; 3]) -> [f64; 3] {
        let (x, y, z, w) = (q.x, q.y, q.z, q.w);
        // t = 2 (q_vec × v); v' = v + w t + q_vec × t
        let t = [
            2.0 * (y * v[2] - z * v[1]),
            2.0 * (z * v[0] - x * v[2]),
            2.0 * (x * v[1] - y * v[0]),
        ];
        [
            v[0] + w * t[0] + (y * t[2] - z * t[1]),
            v[1] + w * t[1] + (z * t[0] - x * t[2]),
            v[2] + w * t[2] + (x * t[1] - y * t[0]),
        ]
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    fn position(p: &Option<fg::Pose>) -> [f64; 3] {
        let v = p.as_ref().unwrap().position.unwrap();
        [v.x, v.y, v.z]
    }

    #[test]
    fn wheels_sit_on_the_axle_at_plus_minus_b_with_their_axis_along_it() {
        let scene = Scene::new(&Config::default());
        let s = scene.shape();
        for theta in [0.0, 0.7, -2.5, 3.1] {
            let pose = [1.5, -0.5, theta];
            let u = scene.update(7, pose, [0.0, 0.0], [0.0, 0.0]);
            let robot = &u.entities[0];
            assert_eq!(robot.id, ROBOT_ENTITY);
            let (st, ct) = theta.sin_cos();
            let left = [-st, ct, 0.0];
            for (wheel, side) in robot.cylinders.iter().zip([1.0, -1.0]) {
                let p = position(&wheel.pose);
                let expect = [
                    pose[0] + side * s.b * left[0],
                    pose[1] + side * s.b * left[1],
                    s.r,
                ];
                assert!(close(p, expect), "{theta}: {p:?} vs {expect:?}");
                let q = wheel.pose.as_ref().unwrap().orientation.unwrap();
                let norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
                assert!((norm - 1.0).abs() < 1e-12);
                let axis = rotate(&q, [0.0, 0.0, 1.0]);
                let along = axis[0] * left[0] + axis[1] * left[1];
                assert!((along.abs() - 1.0).abs() < 1e-12, "{theta}: axis {axis:?}");
            }
            // The body is ahead of M along the heading, the arrow starts at M.
            let body = position(&robot.cubes[0].pose);
            let ahead = (body[0] - pose[0]) * ct + (body[1] - pose[1]) * st;
            assert!(ahead > 0.0 && ahead < s.a + s.r);
            let arrow = position(&robot.arrows[0].pose);
            assert!((arrow[0] - pose[0]).abs() < 1e-12 && (arrow[1] - pose[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn markers_and_path_are_where_the_reference_is() {
        let cfg = Config::default();
        let scene = Scene::new(&cfg);
        let u = scene.update(5_000_000_000, [0.0; 3], [1.0, 2.0], [3.0, 4.0]);
        let ids: Vec<&str> = u.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(
            ids,
            [ROBOT_ENTITY, PATH_ENTITY, DESIRED_ENTITY, LOOKAHEAD_ENTITY]
        );
        for e in &u.entities {
            assert_eq!(e.frame_id, WORLD_FRAME);
            assert_eq!(e.timestamp, Some(fg::Timestamp::new(5, 0)));
            assert!(e.lifetime.is_none());
        }
        let d = position(&u.entities[2].spheres[0].pose);
        let l = position(&u.entities[3].spheres[0].pose);
        assert_eq!((d[0], d[1], l[0], l[1]), (1.0, 2.0, 3.0, 4.0));
        let line = &u.entities[1].lines[0];
        assert_eq!(line.points.len(), PATH_POINTS);
        // Every point of the line is on the reference (the oval: (x − 1)² + y² = 1).
        for p in &line.points {
            assert!(((p.x - 1.0).powi(2) + p.y.powi(2) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn robot_to_world_turns_and_shifts() {
        let p = robot_to_world([1.0, 2.0, std::f64::consts::FRAC_PI_2], [1.0, 0.0]);
        assert!((p[0] - 1.0).abs() < 1e-12 && (p[1] - 3.0).abs() < 1e-12);
    }
}
