//! Viewer scripts (`svocast view --script FILE`): one command a line, so tests and
//! measurements can drive the window without a person at the keyboard.
//!
//! ```text
//! # comment
//! frames N          render N frames
//! key NAME          press and release a key (minifb `Key` names: W, Minus, Key1, Escape)
//! hold NAME N       hold a key down for N frames (a fly-through); NAME+NAME holds several
//! screenshot PATH   save the frame on screen as a PNG
//! quit              exit 0
//! ```

use anyhow::{bail, Context, Result};
use minifb::Key;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Frames(u32),
    Key(Key),
    Hold(Vec<Key>, u32),
    Screenshot(PathBuf),
    Quit,
}

/// Reads and parses a script file.
pub fn load(path: &Path) -> Result<Vec<Command>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading script {}", path.display()))?;
    parse(&text).with_context(|| format!("script {}", path.display()))
}

/// Parses script text; errors name the line.
pub fn parse(text: &str) -> Result<Vec<Command>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cmd = parse_line(line).with_context(|| format!("line {}: '{}'", i + 1, raw.trim()))?;
        out.push(cmd);
    }
    Ok(out)
}

fn parse_line(line: &str) -> Result<Command> {
    let mut words = line.split_whitespace();
    let verb = words.next().unwrap_or("");
    let args: Vec<&str> = words.collect();
    let count = |s: &str| s.parse::<u32>().with_context(|| format!("'{s}' is not a frame count"));
    Ok(match (verb, &args[..]) {
        ("frames", [n]) => Command::Frames(count(n)?),
        ("key", [k]) => Command::Key(key_from_name(k)?),
        ("hold", [k, n]) => Command::Hold(k.split('+').map(key_from_name).collect::<Result<_>>()?, count(n)?),
        // A path may contain spaces.
        ("screenshot", [_, ..]) => Command::Screenshot(PathBuf::from(line["screenshot".len()..].trim())),
        ("quit", []) => Command::Quit,
        ("frames" | "key" | "hold" | "screenshot" | "quit", _) => {
            bail!("wrong arguments (frames N, key NAME, hold NAME N, screenshot PATH, quit)")
        }
        _ => bail!("unknown command '{verb}' (frames, key, hold, screenshot, quit)"),
    })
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

/// A `minifb::Key` from its variant name (exact case).
pub fn key_from_name(name: &str) -> Result<Key> {
    match KEYS.iter().find(|(n, _)| *n == name) {
        Some(&(_, k)) => Ok(k),
        None => bail!("unknown key '{name}' (minifb Key names, e.g. W, Minus, Equal, Key1, Escape)"),
    }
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
    fn errors_name_the_line() {
        let e = format!("{:#}", parse("frames 1\n\nkey Minsu\n").unwrap_err());
        assert!(e.contains("line 3") && e.contains("Minsu"), "{e}");
        let e = format!("{:#}", parse("frames x").unwrap_err());
        assert!(e.contains("line 1"), "{e}");
        let e = format!("{:#}", parse("jump 3").unwrap_err());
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
}
