//! `plant`: the differential-drive robot that slips (SPEC §1–§2), as pure functions.
//!
//! Theory of operation. The state is the pose of the axle midpoint M and the wheel speeds,
//! `s = (x, y, θ, φ̇R, φ̇L)` in (m, m, rad, rad/s, rad/s). Its derivative is kinematics (1) with
//! the slip velocities plus dynamics (2) solved for v̇ with the plant's own (true, uncertain)
//! parameters. [`Model::advance`] integrates one plant tick with fixed-step RK4, the torque held
//! constant (zero-order hold) and the slip and disturbance signals evaluated at the stage times.
//! Time and step come in as arguments: no clock, no I/O, no allocation. Same inputs, same bits.
//! [`watchdog`] holds the torque timeout and the safe state's brake.

pub mod watchdog;

use msgs::config::{Config, PlantConfig, RobotParams};
use msgs::robot::DynamicsCoeffs;
use nalgebra::{Matrix2, SVector, Vector2};

/// The 5-state vector `(x, y, θ, φ̇R, φ̇L)`.
pub type StateVec = SVector<f64, 5>;

/// Plant state in named form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position of M, m.
    pub x: f64,
    /// Position of M, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Right wheel speed φ̇R, rad/s.
    pub w_r: f64,
    /// Left wheel speed φ̇L, rad/s.
    pub w_l: f64,
}

impl State {
    /// At rest at pose (x, y, θ).
    pub fn at_rest(pose: [f64; 3]) -> State {
        State {
            x: pose[0],
            y: pose[1],
            theta: pose[2],
            w_r: 0.0,
            w_l: 0.0,
        }
    }
    /// As a vector for integration.
    pub fn to_vec(self) -> StateVec {
        StateVec::new(self.x, self.y, self.theta, self.w_r, self.w_l)
    }
    /// From a vector.
    pub fn from_vec(v: &StateVec) -> State {
        State {
            x: v[0],
            y: v[1],
            theta: v[2],
            w_r: v[3],
            w_l: v[4],
        }
    }
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_vec().iter().all(|c| c.is_finite())
    }
}

/// Slip signals of SPEC §2 at one instant, already scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Longitudinal slip velocities (γ̇R, γ̇L), m/s.
    pub gamma_dot: [f64; 2],
    /// Their derivatives (γ̈R, γ̈L), m/s².
    pub gamma_ddot: [f64; 2],
    /// Lateral slip velocity η̇, m/s.
    pub eta_dot: f64,
    /// Its derivative η̈, m/s².
    pub eta_ddot: f64,
}

/// The test conditions of SPEC §2, scalable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    /// Factor on the slip signals.
    pub slip_scale: f64,
    /// Factor on τ_d.
    pub disturbance_scale: f64,
}

impl Signals {
    /// From the `[plant]` section.
    pub fn new(p: &PlantConfig) -> Self {
        Signals {
            slip_scale: p.slip_scale,
            disturbance_scale: p.disturbance_scale,
        }
    }

    /// `(γ̇R, γ̇L, η̇) = (1 + sin t, 1 + cos t, sin t)`, `γ̈ = (cos t, −sin t)`, `η̈ = cos t`.
    pub fn slip(&self, t: f64) -> Slip {
        let k = self.slip_scale;
        let (s, c) = t.sin_cos();
        Slip {
            gamma_dot: [k * (1.0 + s), k * (1.0 + c)],
            gamma_ddot: [k * c, -k * s],
            eta_dot: k * s,
            eta_ddot: k * c,
        }
    }

    /// `τ_d(t) = (1 + sin 0.2t, 1 + cos 0.2t)`, N·m.
    pub fn disturbance(&self, t: f64) -> [f64; 2] {
        let k = self.disturbance_scale;
        let (s, c) = (0.2 * t).sin_cos();
        [k * (1.0 + s), k * (1.0 + c)]
    }
}

/// The terms of (2) other than M v̇ and τ, per wheel (R, L): B v, Q γ̈, the scalar of C η̇
/// (the same on both wheels), the scalar of G η̈ (+ on R, − on L) and τ_d.
struct Loads {
    b_v: [f64; 2],
    q_g: [f64; 2],
    c_eta: f64,
    g_eta: f64,
    td: [f64; 2],
}

/// The emulated robot: its true parameters and test signals.
#[derive(Debug, Clone, Copy)]
pub struct Model {
    /// True parameters (nominal × (1 + uncertainty) on masses and inertias).
    pub params: RobotParams,
    /// Coefficients of (2) for `params`.
    pub coeffs: DynamicsCoeffs,
    m_inv: Matrix2<f64>,
    /// Slip and disturbance.
    pub signals: Signals,
}

impl Model {
    /// A model with explicit true parameters and signals.
    pub fn with_params(params: RobotParams, signals: Signals) -> Model {
        let coeffs = msgs::robot::coeffs(&params);
        let m = Matrix2::new(coeffs.m11, coeffs.m12, coeffs.m12, coeffs.m11);
        let m_inv = m
            .try_inverse()
            .expect("M is positive definite for positive masses and inertias");
        Model {
            params,
            coeffs,
            m_inv,
            signals,
        }
    }

    /// The plant of a configuration: nominal robot with `plant.uncertainty` applied.
    pub fn from_config(cfg: &Config) -> Model {
        Model::with_params(
            cfg.robot.with_mass_scale(cfg.plant.uncertainty),
            Signals::new(&cfg.plant),
        )
    }

    /// The mass matrix M of (2).
    pub fn mass_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.coeffs.m11,
            self.coeffs.m12,
            self.coeffs.m12,
            self.coeffs.m11,
        )
    }

    /// ṡ = f(t, s, τ): kinematics (1) and dynamics (2) solved for v̇.
    pub fn derivative(&self, t: f64, s: &StateVec, tau: &Vector2<f64>) -> StateVec {
        let slip = self.signals.slip(t);
        let (theta, w_r, w_l) = (s[2], s[3], s[4]);
        let (fwd, omega) = self.motion(&slip, w_r, w_l);
        let (sin_t, cos_t) = theta.sin_cos();
        let x_dot = fwd * cos_t - slip.eta_dot * sin_t;
        let y_dot = fwd * sin_t + slip.eta_dot * cos_t;
        // (2): M v̇ = τ − B v − Q γ̈ − C η̇ − G η̈ − τ_d, subtracted term by term (not
        // τ − holding_torque: another rounding order would change every run's bits).
        let f = self.loads(t, &slip, w_r, w_l, omega);
        let rhs = Vector2::new(
            tau[0] - f.b_v[0] - f.q_g[0] - f.c_eta - f.g_eta - f.td[0],
            tau[1] - f.b_v[1] - f.q_g[1] - f.c_eta + f.g_eta - f.td[1],
        );
        let v_dot = self.m_inv * rhs;
        StateVec::new(x_dot, y_dot, omega, v_dot[0], v_dot[1])
    }

    /// (1): the forward speed ϑ and the true yaw rate ω of M (slip included) at wheel speeds
    /// (φ̇R, φ̇L).
    fn motion(&self, slip: &Slip, w_r: f64, w_l: f64) -> (f64, f64) {
        let p = &self.params;
        let [g_r, g_l] = slip.gamma_dot;
        (
            p.r * (w_r + w_l) / 2.0 + (g_r + g_l) / 2.0,
            p.r * (w_r - w_l) / (2.0 * p.b) + (g_r - g_l) / (2.0 * p.b),
        )
    }

    /// The terms of (2) besides M v̇ and τ at time t, wheel speeds (φ̇R, φ̇L) and yaw rate ω.
    fn loads(&self, t: f64, slip: &Slip, w_r: f64, w_l: f64, omega: f64) -> Loads {
        let c = &self.coeffs;
        let bw = c.b_coeff * omega;
        let [gg_r, gg_l] = slip.gamma_ddot;
        Loads {
            b_v: [bw * w_l, -bw * w_r],
            q_g: [c.q1 * gg_r + c.q2 * gg_l, c.q2 * gg_r + c.q1 * gg_l],
            c_eta: c.c_coeff * omega * slip.eta_dot,
            g_eta: c.g_coeff * slip.eta_ddot,
            td: self.signals.disturbance(t),
        }
    }

    /// The torque that holds the wheel speeds `v` = (φ̇R, φ̇L) at time t, v̇ = 0 in (2):
    /// `τ = B v + Q γ̈ + C η̇ + G η̈ + τ_d`, with the plant's own parameters and signals, N·m.
    pub fn holding_torque(&self, t: f64, v: [f64; 2]) -> [f64; 2] {
        let slip = self.signals.slip(t);
        let (_, omega) = self.motion(&slip, v[0], v[1]);
        let f = self.loads(t, &slip, v[0], v[1], omega);
        [
            f.b_v[0] + f.q_g[0] + f.c_eta + f.g_eta + f.td[0],
            f.b_v[1] + f.q_g[1] + f.c_eta - f.g_eta + f.td[1],
        ]
    }

    /// (1) inverted: the wheel speeds (φ̇R, φ̇L) that give M the forward speed ϑ (`forward`,
    /// m/s) and the yaw rate ω (`yaw_rate`, rad/s) at time t under the plant's slip:
    /// `φ̇R = (ϑ + bω − γ̇R)/r`, `φ̇L = (ϑ − bω − γ̇L)/r`.
    pub fn wheel_speeds_for(&self, t: f64, forward: f64, yaw_rate: f64) -> [f64; 2] {
        let p = &self.params;
        let [g_r, g_l] = self.signals.slip(t).gamma_dot;
        [
            (forward + p.b * yaw_rate - g_r) / p.r,
            (forward - p.b * yaw_rate - g_l) / p.r,
        ]
    }

    /// One classical RK4 step of length `dt` from time `t`, torque held.
    pub fn rk4_step(&self, t: f64, s: &StateVec, tau: &Vector2<f64>, dt: f64) -> StateVec {
        let h2 = dt / 2.0;
        let k1 = self.derivative(t, s, tau);
        let k2 = self.derivative(t + h2, &(s + k1 * h2), tau);
        let k3 = self.derivative(t + h2, &(s + k2 * h2), tau);
        let k4 = self.derivative(t + dt, &(s + k3 * dt), tau);
        s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    }

    /// Advances the state over one plant tick `[t, t + tick)` in `substeps` RK4 steps with the
    /// torque `tau = (τR, τL)` held. Stage times are `t + i·tick/substeps`, computed from the
    /// integer step index so that no time error accumulates.
    pub fn advance(&self, t: f64, s: &State, tau: [f64; 2], tick: f64, substeps: u32) -> State {
        let tau = Vector2::new(tau[0], tau[1]);
        let h = tick / substeps as f64;
        let mut v = s.to_vec();
        for i in 0..substeps {
            v = self.rk4_step(t + i as f64 * h, &v, &tau, h);
        }
        State::from_vec(&v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> Signals {
        Signals {
            slip_scale: 0.0,
            disturbance_scale: 0.0,
        }
    }

    /// All of SPEC §2: full slip and disturbance.
    fn full() -> Signals {
        Signals {
            slip_scale: 1.0,
            disturbance_scale: 1.0,
        }
    }

    /// SPEC §2's plant: the masses and inertias 20 % heavier, under [`full`] signals.
    fn heavier_under_full_signals() -> Model {
        Model::with_params(RobotParams::default().with_mass_scale(0.2), full())
    }

    #[test]
    fn mass_matrix_is_spec_value_and_positive_definite() {
        let m = Model::with_params(RobotParams::default(), quiet()).mass_matrix();
        assert!((m[(0, 0)] - 0.5275).abs() < 1e-12);
        assert!((m[(0, 1)] + 0.225).abs() < 1e-12);
        assert_eq!(m[(0, 1)], m[(1, 0)]);
        let eig = m.symmetric_eigenvalues();
        assert!(eig.iter().all(|&l| l > 0.0), "eigenvalues {eig}");
        // 0.5275 ± 0.225
        let (lo, hi) = (eig.min(), eig.max());
        assert!((lo - 0.3025).abs() < 1e-9 && (hi - 0.7525).abs() < 1e-9);
    }

    /// Backward drive is unstable in yaw (docs/CONTROLLERS.md, `faults --emulate`: why the heart at 20 N·m
    /// diverges after stalls). Linearised about equal wheel speeds V, unforced and without slip,
    /// the B·v term of (2) gives the differential mode (1, −1) the eigenvalue
    /// λ = −c·r·V / (b·(m11 − m12)), c = mG r²/(2b): with the plant's masses (×1.2) +10 s⁻¹ at
    /// V = −40 rad/s, −10 s⁻¹ at +40 rad/s. Checked on `derivative` by central differences.
    #[test]
    fn backward_drive_is_unstable_in_yaw() {
        let model = Model::with_params(RobotParams::default().with_mass_scale(0.2), quiet());
        let c = &model.coeffs;
        let p = &model.params;
        let lambda = |v: f64| {
            let h = 1e-6;
            let at = |d: f64| {
                let s = StateVec::new(0.0, 0.0, 0.0, v + d, v - d);
                let f = model.derivative(0.0, &s, &Vector2::zeros());
                f[3] - f[4]
            };
            // d/dt (φ̇R − φ̇L) per unit of (φ̇R − φ̇L) = (at(h) − at(−h)) / (2·2h)
            (at(h) - at(-h)) / (4.0 * h)
        };
        let predicted = |v: f64| -c.b_coeff * p.r * v / (p.b * (c.m11 - c.m12));
        assert!((c.b_coeff - 0.45).abs() < 1e-12 && (c.m11 - c.m12 - 0.903).abs() < 1e-3);
        for v in [-40.0, -10.0, 10.0, 40.0] {
            assert!(
                (lambda(v) - predicted(v)).abs() < 1e-6,
                "V = {v}: {} against {}",
                lambda(v),
                predicted(v)
            );
        }
        assert!((lambda(-40.0) - 9.97).abs() < 0.01, "{}", lambda(-40.0));
        assert!(lambda(40.0) < -9.9);
    }

    #[test]
    fn equal_wheel_speeds_without_slip_drive_straight() {
        // Friction-free and unforced, equal wheel speeds stay equal (B v = 0 when ω = 0).
        let model = Model::with_params(RobotParams::default(), quiet());
        let heading = 0.3_f64;
        let mut s = State {
            x: 0.0,
            y: 0.0,
            theta: heading,
            w_r: 4.0,
            w_l: 4.0,
        };
        let dt = 1e-3;
        for k in 0..2000 {
            s = model.advance(k as f64 * dt, &s, [0.0, 0.0], dt, 1);
        }
        let speed = 0.15 * 4.0; // r·φ̇
        assert!((s.theta - heading).abs() < 1e-12);
        assert!((s.x - speed * 2.0 * heading.cos()).abs() < 1e-9);
        assert!((s.y - speed * 2.0 * heading.sin()).abs() < 1e-9);
        assert!((s.w_r - 4.0).abs() < 1e-12 && (s.w_l - 4.0).abs() < 1e-12);
    }

    #[test]
    fn rk4_error_shrinks_sixteenfold_when_step_halves() {
        let model = heavier_under_full_signals();
        let s0 = State {
            x: 0.7,
            y: 1.2,
            theta: 0.1,
            w_r: 3.0,
            w_l: 5.0,
        };
        let run = |n: u32| {
            let h = 1.0 / n as f64;
            let mut s = s0;
            for i in 0..n {
                s = model.advance(i as f64 * h, &s, [0.7, -0.4], h, 1);
            }
            s.to_vec()
        };
        let reference = run(8192);
        let e1 = (run(64) - reference).norm();
        let e2 = (run(128) - reference).norm();
        let ratio = e1 / e2;
        assert!(
            (13.0..19.0).contains(&ratio),
            "ratio {ratio} (e1 {e1}, e2 {e2})"
        );
    }

    /// SPEC §1–§2 written out again, independently of the model's code (its own slip and
    /// disturbance signals, its own coefficients, M⁻¹ by Cramer's rule): the model's derivative
    /// must agree term by term at several states, times, torques and signal scales.
    fn spec_derivative(
        p: &RobotParams,
        k_slip: f64,
        k_dist: f64,
        t: f64,
        s: [f64; 5],
        tau: [f64; 2],
    ) -> [f64; 5] {
        let RobotParams {
            m_g,
            m_w,
            i_g,
            i_w,
            i_d,
            a,
            b,
            r,
            ..
        } = *p;
        let (x_th, w_r, w_l) = (s[2], s[3], s[4]);
        let g = [k_slip * (1.0 + t.sin()), k_slip * (1.0 + t.cos())];
        let gdd = [k_slip * t.cos(), -k_slip * t.sin()];
        let eta = k_slip * t.sin();
        let etadd = k_slip * t.cos();
        let td = [
            k_dist * (1.0 + (0.2 * t).sin()),
            k_dist * (1.0 + (0.2 * t).cos()),
        ];
        let fwd = r * (w_r + w_l) / 2.0 + (g[0] + g[1]) / 2.0;
        let om = r * (w_r - w_l) / (2.0 * b) + (g[0] - g[1]) / (2.0 * b);
        let m11 = m_g * (r * r / 4.0 + a * a * r * r / (4.0 * b * b))
            + r * r / (4.0 * b * b) * (i_g + 2.0 * i_d)
            + 2.0 * m_w * r * r
            + i_w;
        let m12 = m_g * (r * r / 4.0 - a * a * r * r / (4.0 * b * b))
            - r * r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        let q1 = m_g * r / 4.0 * (1.0 + a * a / (b * b)) + r / (4.0 * b) * (i_g + 2.0 * i_d);
        let q2 = m_g * r / 4.0 * (1.0 - a * a / (b * b)) - r / (4.0 * b) * (i_g + 2.0 * i_d);
        let bw = m_g * r * r / (2.0 * b) * om;
        let c = m_g * r / 2.0 * om;
        let gg = m_g * a * r / (2.0 * b);
        // τ − B v − Q γ̈ − C η̇ − G η̈ − τ_d, B = bw [[0, 1], [−1, 0]], G = gg (1, −1)
        let rhs = [
            tau[0] - bw * w_l - (q1 * gdd[0] + q2 * gdd[1]) - c * eta - gg * etadd - td[0],
            tau[1] + bw * w_r - (q2 * gdd[0] + q1 * gdd[1]) - c * eta + gg * etadd - td[1],
        ];
        let det = m11 * m11 - m12 * m12;
        [
            fwd * x_th.cos() - eta * x_th.sin(),
            fwd * x_th.sin() + eta * x_th.cos(),
            om,
            (m11 * rhs[0] - m12 * rhs[1]) / det,
            (-m12 * rhs[0] + m11 * rhs[1]) / det,
        ]
    }

    #[test]
    fn derivative_is_spec_1_and_2_term_by_term() {
        let p = RobotParams::default().with_mass_scale(0.2);
        for (k_slip, k_dist) in [(1.0, 1.0), (0.7, 1.3), (0.0, 0.0), (2.0, 0.0)] {
            let model = Model::with_params(
                p,
                Signals {
                    slip_scale: k_slip,
                    disturbance_scale: k_dist,
                },
            );
            for (i, t) in [0.0, 0.3, 1.7, 4.4, 12.9].into_iter().enumerate() {
                let s = [
                    0.3 * i as f64,
                    -1.1,
                    0.4 + i as f64,
                    3.0 - i as f64,
                    -2.5 + 0.5 * i as f64,
                ];
                let tau = [1.5 - i as f64, 0.25 * i as f64];
                let want = spec_derivative(&p, k_slip, k_dist, t, s, tau);
                let got = model.derivative(
                    t,
                    &StateVec::from_row_slice(&s),
                    &Vector2::new(tau[0], tau[1]),
                );
                for j in 0..5 {
                    assert!(
                        (got[j] - want[j]).abs() < 1e-12 * (1.0 + want[j].abs()),
                        "slip {k_slip} dist {k_dist} t {t} component {j}: {} vs {}",
                        got[j],
                        want[j]
                    );
                }
            }
        }
    }

    #[test]
    fn signals_are_spec_2() {
        let sig = Signals {
            slip_scale: 0.5,
            disturbance_scale: 2.0,
        };
        let t = 0.7f64;
        let sl = sig.slip(t);
        assert_eq!(sl.gamma_dot, [0.5 * (1.0 + t.sin()), 0.5 * (1.0 + t.cos())]);
        assert_eq!(sl.gamma_ddot, [0.5 * t.cos(), -0.5 * t.sin()]);
        assert_eq!(sl.eta_dot, 0.5 * t.sin());
        assert_eq!(sl.eta_ddot, 0.5 * t.cos());
        let td = sig.disturbance(t);
        assert_eq!(
            td,
            [2.0 * (1.0 + (0.2 * t).sin()), 2.0 * (1.0 + (0.2 * t).cos())]
        );
    }

    /// A tick in n substeps is n RK4 steps of tick/n at the stage times t + i·tick/n.
    #[test]
    fn substeps_are_rk4_steps_at_their_own_times() {
        let model = heavier_under_full_signals();
        let s0 = State {
            x: 0.1,
            y: 0.2,
            theta: 0.3,
            w_r: 4.0,
            w_l: -1.0,
        };
        let (t, tick, n) = (2.5, 0.01, 4u32);
        let tau = [3.0, -2.0];
        let got = model.advance(t, &s0, tau, tick, n).to_vec();
        let h = tick / n as f64;
        let mut v = s0.to_vec();
        for i in 0..n {
            v = model.rk4_step(t + i as f64 * h, &v, &Vector2::new(tau[0], tau[1]), h);
        }
        assert_eq!(got.map(f64::to_bits), v.map(f64::to_bits));
        // And differs from one step of the whole tick (the substeps do something).
        let one = model.advance(t, &s0, tau, tick, 1).to_vec();
        assert!((one - got).norm() > 1e-12);
    }

    #[test]
    fn state_finiteness_checks_every_component() {
        let s = State::at_rest([1.0, 2.0, 3.0]);
        assert!(s.is_finite());
        for i in 0..5 {
            let mut v = s.to_vec();
            v[i] = f64::NAN;
            assert!(!State::from_vec(&v).is_finite(), "component {i}");
        }
    }

    #[test]
    fn deterministic_bit_for_bit() {
        let model = heavier_under_full_signals();
        let run = || {
            let mut s = State::at_rest([0.7, 1.2, 0.0]);
            for k in 0..5000 {
                let t = k as f64 * 1e-3;
                s = model.advance(t, &s, [(t * 3.0).sin(), (t * 2.0).cos()], 1e-3, 2);
            }
            s.to_vec().map(f64::to_bits)
        };
        assert_eq!(run(), run());
    }

    /// Under the full slip and disturbance of SPEC §2 and 20 % heavier masses, at several
    /// instants and wheel speeds: the holding torque makes v̇ of (2) vanish, and it is the
    /// closed form B v + Q γ̈ + C η̇ + G η̈ + τ_d written out from SPEC §1 here.
    #[test]
    fn holding_torque_cancels_the_wheel_acceleration() {
        let p = RobotParams::default().with_mass_scale(0.2);
        let model = heavier_under_full_signals();
        let c = msgs::robot::coeffs(&p);
        for (t, v) in [
            (0.0, [0.0, 0.0]),
            (20.0, [-11.0, -9.0]),
            (41.3, [7.5, -3.25]),
        ] {
            let tau = model.holding_torque(t, v);
            let ds = model.derivative(t, &StateVec::new(0.4, -1.0, 2.0, v[0], v[1]), &tau.into());
            assert!(
                ds[3].abs() < 1e-12 && ds[4].abs() < 1e-12,
                "v̇ = ({}, {})",
                ds[3],
                ds[4]
            );
            let (s, co) = t.sin_cos();
            let (gr, gl, eta) = (1.0 + s, 1.0 + co, s);
            let omega = p.r * (v[0] - v[1]) / (2.0 * p.b) + (gr - gl) / (2.0 * p.b);
            let (d_r, d_l) = (1.0 + (0.2 * t).sin(), 1.0 + (0.2 * t).cos());
            let want = [
                c.b_coeff * omega * v[1] + c.q1 * co - c.q2 * s
                    + c.c_coeff * omega * eta
                    + c.g_coeff * co
                    + d_r,
                -c.b_coeff * omega * v[0] + c.q2 * co - c.q1 * s + c.c_coeff * omega * eta
                    - c.g_coeff * co
                    + d_l,
            ];
            for k in 0..2 {
                assert!(
                    (tau[k] - want[k]).abs() < 1e-12,
                    "{t}: {tau:?} against {want:?}"
                );
            }
        }
    }

    /// The wheel speeds for a motion give that motion back through (1): M's speed along its
    /// heading is ϑ and its yaw rate ω, with the slip of SPEC §2 at that instant.
    #[test]
    fn wheel_speeds_for_invert_the_kinematics() {
        let sig = Signals {
            slip_scale: 1.0,
            disturbance_scale: 0.0,
        };
        let model = Model::with_params(RobotParams::default(), sig);
        for (t, fwd, w) in [(20.0, 0.35, 3.0), (60.0, -0.2, -1.5), (1.0, 0.0, 0.0)] {
            let v = model.wheel_speeds_for(t, fwd, w);
            let theta = 0.7_f64;
            let ds = model.derivative(
                t,
                &StateVec::new(0.0, 0.0, theta, v[0], v[1]),
                &Vector2::zeros(),
            );
            let along = ds[0] * theta.cos() + ds[1] * theta.sin();
            assert!((along - fwd).abs() < 1e-12, "{t}: ϑ = {along}");
            assert!((ds[2] - w).abs() < 1e-12, "{t}: ω = {}", ds[2]);
        }
    }
}
