//! Viewer scripts (`svocast view --script FILE`): one command a line, so tests and
//! measurements can drive the window without a person at the keyboard.
//!
//! ```text
//! # comment
//! frames N           render N frames
//! key NAME           press and release a key (W, Minus, 1, Esc; any case)
//! hold NAME N        hold a key down for N frames (a fly-through); NAME+NAME holds several
//! screenshot PATH    save the frame on screen (.png, .jpg or .jpeg)
//! camera EYE TARGET  jump to EYE looking at TARGET, each X,Y,Z as --eye takes it
//!                    (no spaces); the up vector and field of view stay
//! quit               exit 0
//! ```
//!
//! A `camera` jump takes effect from the next frame, as a key press does.
//!
//! Key names are minifb's `Key` names or the friendlier aliases in [`ALIASES`],
//! in any case; [`key_names_help`] lists them all.

use crate::geom::parse_vec3;
use crate::render::ImageFormat;
use glam::Vec3;
use minifb::Key;
use std::path::{Path, PathBuf};

/// A script that cannot be read or run, with the line at fault.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("{}: cannot read the script", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}line {line}: '{text}': {problem}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Line { path: Option<PathBuf>, line: usize, text: String, problem: String },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Frames(u32),
    Key(Key),
    Hold(Vec<Key>, u32),
    Screenshot(PathBuf),
    /// Jump to `eye`, looking at `target`.
    Camera {
        eye: Vec3,
        target: Vec3,
    },
    Quit,
}

/// Reads and parses a script file.
pub fn load(path: &Path) -> Result<Vec<Command>, ScriptError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ScriptError::Read { path: path.to_path_buf(), source })?;
    parse(&text).map_err(|e| match e {
        ScriptError::Line { line, text, problem, .. } => {
            ScriptError::Line { path: Some(path.to_path_buf()), line, text, problem }
        }
        other => other,
    })
}

/// Parses script text; errors name the line.
pub fn parse(text: &str) -> Result<Vec<Command>, ScriptError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cmd = parse_line(line).map_err(|problem| ScriptError::Line {
            path: None,
            line: i + 1,
            text: raw.trim().to_string(),
            problem: problem.0,
        })?;
        out.push(cmd);
    }
    Ok(out)
}

/// What is wrong with one line; [`parse`] adds the line.
struct Problem(String);

fn parse_line(line: &str) -> Result<Command, Problem> {
    let mut words = line.split_whitespace();
    let verb = words.next().unwrap_or("");
    let args: Vec<&str> = words.collect();
    let count = |s: &str| s.parse::<u32>().map_err(|_| Problem(format!("'{s}' is not a frame count")));
    let key = |s: &str| key_from_name(s).ok_or_else(|| Problem(unknown_key(s)));
    Ok(match (verb, &args[..]) {
        ("frames", [n]) => Command::Frames(count(n)?),
        ("key", [k]) => Command::Key(key(k)?),
        ("hold", [k, n]) => Command::Hold(k.split('+').map(key).collect::<Result<_, _>>()?, count(n)?),
        // A path may contain spaces.
        ("screenshot", [_, ..]) => {
            let path = PathBuf::from(line["screenshot".len()..].trim());
            if let Err(e) = ImageFormat::from_path(&path) {
                return Err(Problem(crate::util::error_chain(&e)));
            }
            Command::Screenshot(path)
        }
        ("camera", [e, t]) => {
            let point = |s: &str, what: &str| parse_vec3(s).map_err(|e| Problem(format!("{what}: {e}")));
            let (eye, target) = (point(e, "the eye")?, point(t, "the target")?);
            if crate::geom::unit_or_zero(target - eye) == Vec3::ZERO {
                return Err(Problem(
                    "the eye and the target are the same point: no direction to look in".into(),
                ));
            }
            Command::Camera { eye, target }
        }
        ("quit", []) => Command::Quit,
        ("frames" | "key" | "hold" | "screenshot" | "camera" | "quit", _) => return Err(Problem(
            "wrong arguments (frames N, key NAME, hold NAME N, screenshot PATH, camera X,Y,Z X,Y,Z, quit)"
                .into(),
        )),
        _ => {
            return Err(Problem(format!(
                "unknown command '{verb}' (frames, key, hold, screenshot, camera, quit)"
            )))
        }
    })
}

fn unknown_key(name: &str) -> String {
    format!("unknown key '{name}' (key names: {})", key_names_help())
}

macro_rules! key_names {
    ($($k:ident)*) => {
        /// Every named `minifb::Key`, by its variant name.
        pub const KEYS: &[(&str, Key)] = &[$((stringify!($k), Key::$k)),*];
    };
}

key_names! {
    Key0 Key1 Key2 Key3 Key4 Key5 Key6 Key7 Key8 Key9
    A B C D E F G H I J K L M N O P Q R S T U V W X Y Z
    F1 F2 F3 F4 F5 F6 F7 F8 F9 F10 F11 F12 F13 F14 F15
    Down Left Right Up Apostrophe Backquote Backslash Comma Equal LeftBracket Minus Period
    RightBracket Semicolon Slash Backspace Delete End Enter Escape Home Insert Menu PageDown PageUp
    Pause Space Tab NumLock CapsLock ScrollLock LeftShift RightShift LeftCtrl RightCtrl
    NumPad0 NumPad1 NumPad2 NumPad3 NumPad4 NumPad5 NumPad6 NumPad7 NumPad8 NumPad9
    NumPadDot NumPadSlash NumPadAsterisk NumPadMinus NumPadPlus NumPadEnter
    LeftAlt RightAlt LeftSuper RightSuper
}

/// Friendlier names for keys, as people write them: digits as themselves,
/// the usual short forms, and the symbols on the keys the viewer uses.
pub const ALIASES: &[(&str, Key)] = &[
    ("0", Key::Key0),
    ("1", Key::Key1),
    ("2", Key::Key2),
    ("3", Key::Key3),
    ("4", Key::Key4),
    ("5", Key::Key5),
    ("6", Key::Key6),
    ("7", Key::Key7),
    ("8", Key::Key8),
    ("9", Key::Key9),
    ("esc", Key::Escape),
    ("return", Key::Enter),
    ("shift", Key::LeftShift),
    ("ctrl", Key::LeftCtrl),
    ("control", Key::LeftCtrl),
    ("alt", Key::LeftAlt),
    ("super", Key::LeftSuper),
    ("-", Key::Minus),
    ("=", Key::Equal),
    ("+", Key::NumPadPlus),
    ("plus", Key::NumPadPlus),
    ("pgup", Key::PageUp),
    ("pgdn", Key::PageDown),
    ("del", Key::Delete),
    ("ins", Key::Insert),
];

/// A `minifb::Key` from its variant name or an [`ALIASES`] name, in any case.
pub fn key_from_name(name: &str) -> Option<Key> {
    KEYS.iter().chain(ALIASES).find(|(n, _)| n.eq_ignore_ascii_case(name)).map(|&(_, k)| k)
}

/// Every accepted key name, runs such as A–Z written as ranges, each key's
/// aliases in brackets after it; for the help text and error messages.
pub fn key_names_help() -> String {
    let aliases = |k: Key| -> String {
        let a: Vec<&str> = ALIASES.iter().filter(|&&(_, x)| x == k).map(|&(n, _)| n).collect();
        if a.is_empty() {
            String::new()
        } else {
            format!(" ({})", a.join("/"))
        }
    };
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < KEYS.len() {
        // A run of names that differ only in a trailing count (Key0..Key9,
        // F1..F15, NumPad0..NumPad9) or single letters (A..Z).
        let stem = |n: &str| n.trim_end_matches(|c: char| c.is_ascii_digit()).to_string();
        let letter = |n: &str| n.len() == 1 && n.chars().all(|c| c.is_ascii_uppercase());
        let (name, _) = KEYS[i];
        let same = |n: &str| {
            if letter(name) {
                letter(n)
            } else {
                stem(n) == stem(name) && stem(n).len() < n.len()
            }
        };
        let mut j = i + 1;
        while j < KEYS.len() && same(KEYS[j].0) {
            j += 1;
        }
        if j - i >= 3 {
            let last = KEYS[j - 1].0;
            let digits = name.starts_with("Key");
            out.push(format!("{name}–{last}{}", if digits { " (or 0–9)" } else { "" }));
        } else {
            for &(n, k) in &KEYS[i..j] {
                out.push(format!("{n}{}", aliases(k)));
            }
        }
        i = j;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_commands_comments_and_blank_lines() {
        let s = "# fly\n\nframes 3\nkey Minus  # lower\nhold W+Left 10\nscreenshot out dir/a.png\nquit\n";
        assert_eq!(
            parse(s).unwrap(),
            vec![
                Command::Frames(3),
                Command::Key(Key::Minus),
                Command::Hold(vec![Key::W, Key::Left], 10),
                Command::Screenshot("out dir/a.png".into()),
                Command::Quit
            ]
        );
    }

    #[test]
    fn camera_takes_an_eye_and_a_target() {
        assert_eq!(
            parse("camera 0.5,-1,2e-1 0,0.1,0\n").unwrap(),
            vec![Command::Camera { eye: Vec3::new(0.5, -1.0, 0.2), target: Vec3::new(0.0, 0.1, 0.0) }]
        );
        for (bad, why) in [
            ("camera 1,2,3", "wrong arguments"),
            ("camera 1,2 0,0,0", "the eye: expected three finite numbers X,Y,Z"),
            ("camera 1,2,3 0,0,nan", "the target: expected"),
            ("camera 1,2,3 1,2,3", "same point"),
            ("camera 1, 2, 3 0,0,0", "wrong arguments"),
        ] {
            let e = parse(&format!("frames 1\n{bad}\n")).unwrap_err().to_string();
            assert!(e.contains("line 2") && e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("frames 1\n\nkey Minsu\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("Minsu"), "{e}");
        let e = parse("frames x").unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        let e = parse("jump 3").unwrap_err().to_string();
        assert!(e.contains("unknown command"), "{e}");
        assert!(parse("quit now").is_err());
    }

    #[test]
    fn every_key_name_round_trips_through_debug() {
        assert_eq!(KEYS.len(), Key::Unknown as usize);
        for &(n, k) in KEYS {
            assert_eq!(format!("{k:?}"), n);
        }
    }

    #[test]
    fn key_names_are_forgiving_and_all_listed() {
        for (name, key) in [
            ("minus", Key::Minus),
            ("MINUS", Key::Minus),
            ("-", Key::Minus),
            ("1", Key::Key1),
            ("key1", Key::Key1),
            ("Shift", Key::LeftShift),
            ("leftshift", Key::LeftShift),
            ("ESC", Key::Escape),
            ("escape", Key::Escape),
            ("p", Key::P),
            ("numpadplus", Key::NumPadPlus),
            ("+", Key::NumPadPlus),
        ] {
            assert_eq!(key_from_name(name), Some(key), "{name}");
        }
        assert_eq!(key_from_name("Minsu"), None);
        assert_eq!(
            parse("key shift\nhold SHIFT+w 2\nkey esc\n").unwrap(),
            vec![
                Command::Key(Key::LeftShift),
                Command::Hold(vec![Key::LeftShift, Key::W], 2),
                Command::Key(Key::Escape)
            ]
        );
        let help = key_names_help();
        for want in [
            "A–Z",
            "Key0–Key9 (or 0–9)",
            "F1–F15",
            "NumPad0–NumPad9",
            "Escape (esc)",
            "LeftShift (shift)",
            "Minus (-)",
        ] {
            assert!(help.contains(want), "{want} in {help}");
        }
        // Every name outside those ranges is an entry of its own, with its aliases.
        let entries: Vec<&str> = help.split(", ").collect();
        let entry = |name: &str| entries.iter().find(|e| e.split(' ').next() == Some(name)).copied();
        let digits = |t: &str| !t.is_empty() && t.chars().all(|c| c.is_ascii_digit());
        let in_range = |n: &str| {
            n.len() == 1 || ["Key", "F", "NumPad"].iter().any(|p| n.strip_prefix(p).is_some_and(digits))
        };
        for &(n, k) in KEYS.iter().filter(|(n, _)| !in_range(n)) {
            let e = entry(n).unwrap_or_else(|| panic!("{n} listed in {help}"));
            for &(a, _) in ALIASES.iter().filter(|&&(_, x)| x == k) {
                assert!(e.contains(&format!("({a}")) || e.contains(&format!("/{a}")), "{a} with {e}");
            }
        }
    }

    #[test]
    fn a_screenshot_must_name_a_picture_format() {
        let e = parse("frames 1\nscreenshot shot.tiff\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains(".tiff"), "{e}");
        assert!(parse("screenshot a.JPG\n").is_ok());
    }
}
