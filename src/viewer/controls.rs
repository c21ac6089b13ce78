//! The viewer's state and what each key does to it. Window keys and script keys
//! both go through [`Controls::press`] and [`Controls::step`], so a scripted press
//! is indistinguishable from a real one.

use crate::geom::RootCube;
use crate::render::framing::view_basis;
use crate::render::{Camera, View};
use crate::traverse::Algo;
use glam::Vec3;
use minifb::Key;

/// The keys and what they do, for `H` and the notes.
pub const HELP: &[(&str, &str)] = &[
    ("W / S", "move forward / back"),
    ("A / D", "move left / right"),
    ("Q / E", "move down / up"),
    ("Shift", "move 4x faster"),
    ("arrows, left-drag", "look (yaw / pitch)"),
    ("Minus / Equal", "lower / raise the stop depth (turns automatic LOD off)"),
    ("L", "toggle automatic level of detail"),
    ("1 .. 6", "view: shaded, normals, depth near, depth far, node index, traversal cost"),
    ("T", "next traversal algorithm"),
    ("I / O", "toggle a scene's shadows / ambient occlusion (view --scene)"),
    ("P", "save a screenshot svocast-shot-NNN.png"),
    ("H", "print these controls"),
    ("Esc", "quit"),
];

/// The controls as text, one key per line.
pub fn help_text() -> String {
    let mut s = String::from("svocast view controls:\n");
    for (k, what) in HELP {
        s.push_str(&format!("  {k:<18} {what}\n"));
    }
    s
}

/// What a key press asks of the application beyond changing [`Controls`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Screenshot,
    Help,
    Quit,
}

/// Multiplier on movement speed while Shift is held.
const FAST: f32 = 4.0;
/// Arrow-key look rate, radians per second.
const LOOK_RATE: f32 = 1.5;
/// Pitch stays short of straight up or down, where yaw is undefined.
const MAX_PITCH: f32 = 1.55;

/// Camera pose, stop depth, view and algorithm: everything the keys change.
#[derive(Clone, Debug)]
pub struct Controls {
    pub eye: Vec3,
    /// Radians about `up`; 0 looks along the default view's forward direction
    /// flattened onto the horizon (−Z for a Y-up model).
    pub yaw: f32,
    /// Radians above the horizon (the plane perpendicular to `up`).
    pub pitch: f32,
    pub fov_deg: f32,
    pub stop_depth: u32,
    pub levels: u32,
    /// Automatic level of detail: each ray stops at the first node no larger
    /// than `lod` × its pixel ([`Targets::lod`](crate::render::Targets::lod)),
    /// under a stop depth set from the nearest hit (where the finest pixels
    /// are) that bounds what a streamed model needs loaded.
    pub auto_lod: bool,
    /// The automatic level of detail's factor on the pixel footprint.
    pub lod: f32,
    pub view: View,
    pub algo: Algo,
    /// A scene's shadows and ambient occlusion are on (keys I and O; they
    /// change nothing without a scene that has them).
    pub shadows: bool,
    pub ao: bool,
    /// Model units per second at normal speed.
    pub speed: f32,
    /// Unit up vector: yaw turns about it, Q and E move along it.
    up: Vec3,
    /// Unit horizontal directions at yaw 0 and yaw +90°.
    ahead: Vec3,
    side: Vec3,
    root: RootCube,
}

impl Controls {
    /// Starts at `start`'s eye, looking where it looks, with its up vector and
    /// field of view: `svocast view` opens where `svocast render` would look.
    pub fn new(root: RootCube, levels: u32, start: &Camera) -> Controls {
        let (back, _, up) = view_basis(start.up);
        let ahead = -back;
        let side = ahead.cross(up);
        let mut c = Controls {
            eye: start.eye,
            yaw: 0.0,
            pitch: 0.0,
            fov_deg: start.fov_deg,
            stop_depth: levels,
            levels,
            auto_lod: true,
            lod: 1.0,
            view: View::Shaded,
            algo: Algo::fastest(),
            shadows: true,
            ao: true,
            // Crossing the model takes about two seconds whatever its units.
            speed: 0.5 * root.size,
            up,
            ahead,
            side,
            root,
        };
        c.aim(start.forward());
        c
    }

    /// Jumps to `eye`, looking at `target` (a script's `camera`), keeping the
    /// up vector and field of view. A target straight above or below the eye
    /// is looked at as nearly as the pitch limit allows.
    pub fn look_at(&mut self, eye: Vec3, target: Vec3) {
        self.eye = eye;
        let f = crate::geom::unit_or_zero(target - eye);
        if f != Vec3::ZERO {
            self.aim(f);
        }
    }

    /// Yaw and pitch to look along the unit vector `f`.
    fn aim(&mut self, f: Vec3) {
        self.yaw = f.dot(self.side).atan2(f.dot(self.ahead)).rem_euclid(std::f32::consts::TAU);
        self.pitch = f.dot(self.up).clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
    }

    pub fn forward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        (self.ahead * cy + self.side * sy) * cp + self.up * sp
    }

    pub fn camera(&self, width: u32, height: u32) -> Camera {
        Camera::new(self.eye, self.eye + self.forward(), self.up, self.fov_deg, width, height)
    }

    pub fn root(&self) -> RootCube {
        self.root
    }

    /// A key went down (a window key-press edge or a scripted `key`).
    pub fn press(&mut self, key: Key) -> Option<Action> {
        let view = match key {
            Key::Key1 => Some(View::Shaded),
            Key::Key2 => Some(View::Normals),
            Key::Key3 => Some(View::DepthNear),
            Key::Key4 => Some(View::DepthFar),
            Key::Key5 => Some(View::NodeIndex),
            Key::Key6 => Some(View::Cost),
            _ => None,
        };
        if let Some(v) = view {
            self.view = v;
            return None;
        }
        match key {
            Key::Minus | Key::NumPadMinus => {
                self.auto_lod = false;
                self.stop_depth = self.stop_depth.saturating_sub(1).max(1).min(self.levels);
            }
            Key::Equal | Key::NumPadPlus => {
                self.auto_lod = false;
                self.stop_depth = (self.stop_depth + 1).min(self.levels);
            }
            Key::L => self.auto_lod = !self.auto_lod,
            Key::T => {
                let all = Algo::ALL;
                let i = all.iter().position(|&a| a == self.algo).unwrap_or(0);
                self.algo = all[(i + 1) % all.len()];
            }
            Key::I => self.shadows = !self.shadows,
            Key::O => self.ao = !self.ao,
            Key::P => return Some(Action::Screenshot),
            Key::H => return Some(Action::Help),
            Key::Escape => return Some(Action::Quit),
            _ => {}
        }
        None
    }

    /// Applies the keys held during a frame of `dt` seconds and a mouse drag of
    /// `drag` pixels in a window `height` pixels tall.
    pub fn step(&mut self, held: &[Key], dt: f32, drag: (f32, f32), height: u32) {
        let down = |k: Key| held.contains(&k);
        let axis = |neg: Key, pos: Key| (down(pos) as i32 - down(neg) as i32) as f32;
        let fast = if down(Key::LeftShift) || down(Key::RightShift) { FAST } else { 1.0 };

        // Dragging turns the view by the angle the dragged pixels subtend, so
        // the point under the cursor stays under it.
        let rad_per_px = self.fov_deg.to_radians() / height.max(1) as f32;
        self.yaw += axis(Key::Left, Key::Right) * LOOK_RATE * dt - drag.0 * rad_per_px;
        self.pitch += axis(Key::Down, Key::Up) * LOOK_RATE * dt + drag.1 * rad_per_px;
        self.pitch = self.pitch.clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = self.yaw.rem_euclid(std::f32::consts::TAU);

        let f = self.forward();
        let r = f.cross(self.up).normalize_or_zero();
        let dir = f * axis(Key::S, Key::W) + r * axis(Key::A, Key::D) + self.up * axis(Key::Q, Key::E);
        self.eye += dir.normalize_or_zero() * self.speed * fast * dt;
    }

    /// The automatic level of detail's stop depth from the last frame's
    /// nearest hit distance, seen through `camera` (the rule is
    /// [`Camera::lod_depth`]'s, on the footprint times [`Controls::lod`]):
    /// the depth the nearest pixel's ray cone stops at, the deepest any needs.
    pub fn update_lod(&mut self, camera: &Camera, nearest: Option<f32>) {
        if self.auto_lod {
            if let Some(z) = nearest {
                // The footprint is linear in the distance.
                let z = z * self.lod;
                self.stop_depth = camera.lod_depth(&self.root, self.levels, z, Some(self.stop_depth));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls() -> Controls {
        let root = RootCube { min: Vec3::ZERO, size: 2.0 };
        Controls::new(root, 8, &Camera::fit(&root.into(), Vec3::Y, 40.0, 320, 240))
    }

    #[test]
    fn depth_keys_turn_automatic_lod_off_and_clamp() {
        let mut c = controls();
        assert!(c.auto_lod);
        c.press(Key::Equal);
        assert!(!c.auto_lod);
        assert_eq!(c.stop_depth, 8);
        for _ in 0..20 {
            c.press(Key::Minus);
        }
        assert_eq!(c.stop_depth, 1);
        assert!(c.shadows && c.ao);
        c.press(Key::I);
        c.press(Key::O);
        assert!(!c.shadows && !c.ao, "I and O toggle shadows and AO");
        c.press(Key::O);
        assert!(c.ao);
        c.press(Key::L);
        assert!(c.auto_lod);
        c.update_lod(&c.camera(320, 240), Some(1.0));
        assert!(c.stop_depth > 1);
    }

    #[test]
    fn views_algorithms_and_actions() {
        let mut c = controls();
        c.press(Key::Key3);
        assert_eq!(c.view, View::DepthNear);
        c.press(Key::Key6);
        assert_eq!(c.view, View::Cost);
        let a = c.algo;
        for _ in 0..Algo::ALL.len() {
            c.press(Key::T);
        }
        assert_eq!(c.algo, a, "T cycles through every algorithm");
        assert_eq!(c.press(Key::Escape), Some(Action::Quit));
        assert_eq!(c.press(Key::P), Some(Action::Screenshot));
    }

    #[test]
    fn starts_where_the_camera_looks_and_movement_scales() {
        let c = controls();
        let start = Camera::fit(&c.root().into(), Vec3::Y, 40.0, 320, 240);
        assert!((c.forward() - start.forward()).length() < 1e-6);
        assert_eq!(c.camera(320, 240).eye, start.eye);
        let mut m = c.clone();
        m.step(&[Key::W], 0.5, (0.0, 0.0), 240);
        assert!(((m.eye - c.eye).length() - 0.5 * m.speed).abs() < 1e-5);
        let mut f = c.clone();
        f.step(&[Key::W, Key::LeftShift], 0.5, (0.0, 0.0), 240);
        assert!(((f.eye - c.eye).length() - 2.0 * m.speed).abs() < 1e-5);
        let mut l = c.clone();
        l.step(&[Key::Right], 0.1, (0.0, 0.0), 240);
        assert!(l.yaw != c.yaw && l.eye == c.eye);
    }

    #[test]
    fn look_at_jumps_and_aims_at_the_target() {
        let mut c = controls();
        let (eye, target) = (Vec3::new(0.5, 1.5, -3.0), Vec3::new(1.2, 0.9, 1.1));
        c.look_at(eye, target);
        let cam = c.camera(320, 240);
        assert_eq!(cam.eye, eye);
        assert!((cam.forward() - (target - eye).normalize()).length() < 1e-5);
        // Straight down: as far down as the pitch limit goes.
        c.look_at(Vec3::new(1.0, 5.0, 1.0), Vec3::new(1.0, 0.0, 1.0));
        assert_eq!(c.pitch, -MAX_PITCH);
        // No direction: the eye moves, the view direction stays.
        let f = c.forward();
        c.look_at(Vec3::ONE, Vec3::ONE);
        assert_eq!((c.eye, c.forward()), (Vec3::ONE, f));
    }

    #[test]
    fn any_start_camera_and_up_vector_is_kept() {
        let root = RootCube { min: Vec3::ZERO, size: 2.0 };
        for (eye, target, up, fov) in [
            (Vec3::new(3.0, 1.0, -2.0), Vec3::new(0.5, 0.2, 0.1), Vec3::Y, 55.0),
            (Vec3::new(0.0, -4.0, 1.0), Vec3::ZERO, Vec3::Z, 30.0),
            (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.0, 0.5), Vec3::new(0.0, 1.0, 1.0), 70.0),
        ] {
            let start = Camera::new(eye, target, up, fov, 64, 48);
            let c = Controls::new(root, 8, &start);
            let cam = c.camera(64, 48);
            assert_eq!(cam.eye, start.eye);
            assert!((cam.forward() - start.forward()).length() < 1e-5, "{up}");
            assert!((cam.true_up() - start.true_up()).length() < 1e-5, "{up}");
            assert_eq!(cam.fov_deg, fov);
            // Q and E move along the given up vector.
            let mut e = c.clone();
            e.step(&[Key::E], 1.0, (0.0, 0.0), 48);
            assert!(((e.eye - c.eye).normalize() - up.normalize()).length() < 1e-5);
        }
    }
}
