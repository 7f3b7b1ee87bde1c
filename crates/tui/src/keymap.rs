//! Key map: raw key events → [`Command`]s, from a TOML file with embedded defaults
//! (`crates/tui/src/keys.toml`), overridable per action by `--keys PATH` or
//! `~/.config/agrivln/keys.toml`.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::action::Command;
use agrivln_core::fsio::{self, FileError};

/// The default key map, as shipped.
pub const DEFAULT: &str = include_str!("keys.toml");

pub use crate::context::Context;

/// One key with its modifiers, normalised so that `G` and `shift+g` compare equal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Key {
    code: KeyCodeOrd,
    ctrl: bool,
    alt: bool,
    shift: bool,
}

/// `KeyCode` has no `Ord`; the codes we bind are kept in this small mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum KeyCodeOrd {
    Char(char),
    F(u8),
    Named(u8),
}

const NAMED: [(&str, KeyCode); 12] = [
    ("space", KeyCode::Char(' ')),
    ("enter", KeyCode::Enter),
    ("esc", KeyCode::Esc),
    ("tab", KeyCode::Tab),
    ("backtab", KeyCode::BackTab),
    ("left", KeyCode::Left),
    ("right", KeyCode::Right),
    ("up", KeyCode::Up),
    ("down", KeyCode::Down),
    ("pageup", KeyCode::PageUp),
    ("pagedown", KeyCode::PageDown),
    ("home", KeyCode::Home),
];
const END: u8 = NAMED.len() as u8;
const BACKSPACE: u8 = END + 1;

impl Key {
    /// Ctrl-C, which quits whatever the key map binds it to (crates/tui/src/input.rs).
    pub(crate) const CTRL_C: Key = Key {
        code: KeyCodeOrd::Char('c'),
        ctrl: true,
        alt: false,
        shift: false,
    };

    /// The key of a terminal key event (`None` for keys the viewer never binds).
    pub(crate) fn from_event(ev: &KeyEvent) -> Option<Key> {
        let code = match ev.code {
            KeyCode::Char(c) => KeyCodeOrd::Char(c),
            KeyCode::F(n) => KeyCodeOrd::F(n),
            KeyCode::End => KeyCodeOrd::Named(END),
            KeyCode::Backspace => KeyCodeOrd::Named(BACKSPACE),
            other => KeyCodeOrd::Named(NAMED.iter().position(|(_, k)| *k == other)? as u8),
        };
        let m = ev.modifiers;
        // A typed character already carries its shift ("G"); terminals differ in whether
        // they also report SHIFT, so it is dropped for characters.
        let shift = m.contains(KeyModifiers::SHIFT) && !matches!(code, KeyCodeOrd::Char(_));
        Some(Key {
            code,
            ctrl: m.contains(KeyModifiers::CONTROL),
            alt: m.contains(KeyModifiers::ALT),
            shift,
        })
    }

    /// Parses `g`, `G`, `?`, `space`, `ctrl+c`, `shift+left`, `f5` …
    pub fn parse(s: &str) -> Result<Key, String> {
        let mut ctrl = false;
        let mut alt = false;
        let mut shift = false;
        let mut rest = s;
        loop {
            let lower = rest.to_ascii_lowercase();
            if let Some(r) = lower.strip_prefix("ctrl+").filter(|r| !r.is_empty()) {
                ctrl = true;
                rest = &rest[rest.len() - r.len()..];
            } else if let Some(r) = lower.strip_prefix("alt+").filter(|r| !r.is_empty()) {
                alt = true;
                rest = &rest[rest.len() - r.len()..];
            } else if let Some(r) = lower.strip_prefix("shift+").filter(|r| !r.is_empty()) {
                shift = true;
                rest = &rest[rest.len() - r.len()..];
            } else {
                break;
            }
        }
        let bad = || {
            format!(
                "{s:?} is not a key: expected a character or one of space, enter, esc, tab, backtab, left, right, up, down, pageup, pagedown, home, end, backspace, f1…f12, with ctrl+/alt+/shift+"
            )
        };
        let mut chars = rest.chars();
        let code = match (chars.next(), chars.next()) {
            (Some(c), None) => {
                if shift {
                    shift = false;
                    KeyCodeOrd::Char(c.to_ascii_uppercase())
                } else {
                    KeyCodeOrd::Char(c)
                }
            }
            _ => {
                let lower = rest.to_ascii_lowercase();
                if lower == "end" {
                    KeyCodeOrd::Named(END)
                } else if lower == "backspace" {
                    KeyCodeOrd::Named(BACKSPACE)
                } else if let Some(i) = NAMED.iter().position(|(n, _)| *n == lower) {
                    if i == 0 {
                        KeyCodeOrd::Char(' ')
                    } else {
                        KeyCodeOrd::Named(i as u8)
                    }
                } else if let Some(n) = lower
                    .strip_prefix('f')
                    .and_then(|n| n.parse::<u8>().ok())
                    .filter(|n| (1..=12).contains(n))
                {
                    KeyCodeOrd::F(n)
                } else {
                    return Err(bad());
                }
            }
        };
        Ok(Key {
            code,
            ctrl,
            alt,
            shift,
        })
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ctrl {
            f.write_str("ctrl+")?;
        }
        if self.alt {
            f.write_str("alt+")?;
        }
        if self.shift {
            f.write_str("shift+")?;
        }
        match self.code {
            KeyCodeOrd::Char(' ') => f.write_str("space"),
            KeyCodeOrd::Char(c) => write!(f, "{c}"),
            KeyCodeOrd::F(n) => write!(f, "f{n}"),
            KeyCodeOrd::Named(END) => f.write_str("end"),
            KeyCodeOrd::Named(BACKSPACE) => f.write_str("backspace"),
            KeyCodeOrd::Named(i) => f.write_str(match NAMED[i as usize].0 {
                "left" => "←",
                "right" => "→",
                "up" => "↑",
                "down" => "↓",
                n => n,
            }),
        }
    }
}

/// The live bindings: for each context, each action's keys.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyMap {
    sections: BTreeMap<Context, BTreeMap<Command, Vec<Key>>>,
    /// `[export] folder`: where the export key writes figures, unless `--figures` says.
    figures: Option<PathBuf>,
}

impl KeyMap {
    /// The shipped defaults.
    pub fn defaults() -> KeyMap {
        let mut m = KeyMap {
            sections: BTreeMap::new(),
            figures: None,
        };
        m.apply(DEFAULT).expect("default key map parses");
        m
    }

    /// The defaults with a user file applied on top (actions listed there replace theirs).
    /// A map the viewer could not be left with, or that is ambiguous, is refused (see
    /// [`KeyMap::validate`]).
    pub(crate) fn with_overrides(text: &str) -> Result<KeyMap, String> {
        let mut m = KeyMap::defaults();
        m.apply(text)?;
        m.validate()?;
        Ok(m)
    }

    /// Refuses a key bound to two actions in one section (only one of them could ever
    /// happen, and which one would depend on the order of the actions), and a map that
    /// leaves some screen with no key that quits.
    fn validate(&self) -> Result<(), String> {
        for (ctx, actions) in &self.sections {
            let mut seen: BTreeMap<Key, Command> = BTreeMap::new();
            for (&action, keys) in actions {
                for &k in keys {
                    match seen.get(&k) {
                        Some(&other) if other != action => {
                            let s = ctx.name();
                            return Err(format!(
                                "{s}.{} and {s}.{} both bind \"{k}\": a key does one thing in a section, so remove it from one of them",
                                other.name(),
                                action.name()
                            ));
                        }
                        _ => {
                            seen.insert(k, action);
                        }
                    }
                }
            }
        }
        for stack in Context::STACKS {
            let ctx = stack[0];
            if !self.quit_keys(stack).is_empty() {
                continue;
            }
            let bound: Vec<(Context, Key)> = stack
                .iter()
                .flat_map(|&c| self.keys(c, Command::Quit).iter().map(move |&k| (c, k)))
                .collect();
            let Some(&(qc, k)) = bound.first() else {
                return Err(format!(
                    "{}.quit lists no key, so nothing would quit the viewer: give it at least one, e.g. quit = [\"q\", \"ctrl+c\"]",
                    Context::Global.name()
                ));
            };
            // Every key of quit is taken by another action in a section looked up first.
            let (sc, other) = stack
                .iter()
                .find_map(|&c| {
                    let (a, _) = self
                        .sections
                        .get(&c)?
                        .iter()
                        .find(|(_, ks)| ks.contains(&k))?;
                    Some((c, *a))
                })
                .unwrap_or((qc, Command::Quit));
            return Err(format!(
                "{}.{} takes \"{k}\" from {}.quit, so no key would quit in [{}]: bind quit to a key [{}] leaves free, or {} to another key",
                sc.name(),
                other.name(),
                qc.name(),
                ctx.name(),
                sc.name(),
                other.name()
            ));
        }
        Ok(())
    }

    /// The keys that do `action` when looked up in `contexts`: those bound to it that no
    /// earlier context takes for something else. Ctrl-C always quits, and does nothing else.
    pub(crate) fn live_keys(&self, contexts: &[Context], action: Command) -> Vec<Key> {
        let mut out: Vec<Key> = Vec::new();
        for &c in contexts {
            for &k in self.keys(c, action) {
                let acts = if k == Key::CTRL_C {
                    action == Command::Quit
                } else {
                    self.lookup(contexts, k) == Some(action)
                };
                if acts && !out.contains(&k) {
                    out.push(k);
                }
            }
        }
        out
    }

    fn quit_keys(&self, contexts: &[Context]) -> Vec<Key> {
        self.live_keys(contexts, Command::Quit)
    }

    /// The keys that do `action` in `contexts` as text, e.g. `q/ctrl+c`.
    pub(crate) fn describe_live(&self, contexts: &[Context], action: Command) -> String {
        let keys: Vec<String> = self
            .live_keys(contexts, action)
            .iter()
            .map(ToString::to_string)
            .collect();
        keys.join("/")
    }

    /// Loads `--keys PATH`, else `~/.config/agrivln/keys.toml` when it exists, else the
    /// defaults.
    pub fn load(path: Option<&Path>) -> Result<KeyMap, FileError> {
        let path: Option<PathBuf> = match path {
            Some(p) => Some(p.to_path_buf()),
            None => user_file().filter(|p| p.is_file()),
        };
        let Some(path) = path else {
            return Ok(KeyMap::defaults());
        };
        let text =
            String::from_utf8_lossy(&fsio::read_bytes(&path, fsio::FileKind::Text)?).into_owned();
        KeyMap::with_overrides(&text)
            .map_err(|e| FileError::new(&path, format!("bad key map: {e}")))
    }

    fn apply(&mut self, text: &str) -> Result<(), String> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
        for (section, v) in &table {
            if section == "export" {
                self.figures = Some(export_folder(v)?);
                continue;
            }
            let ctx = Context::ALL
                .into_iter()
                .find(|c| c.name() == section)
                .ok_or_else(|| {
                    format!(
                        "unknown section [{section}]: expected global, browser, episode, cursor, annotate, dashboard or export"
                    )
                })?;
            let actions = v
                .as_table()
                .ok_or_else(|| format!("[{section}] must be a table of action = [keys]"))?;
            for (name, keys) in actions {
                let action = Command::from_name(name).ok_or_else(|| {
                    let known: Vec<&str> = Command::ALL.iter().map(|a| a.name()).collect();
                    format!(
                        "unknown action {name:?} in [{section}]; actions: {}",
                        known.join(", ")
                    )
                })?;
                let list: Vec<&str> = match keys {
                    toml::Value::String(s) => vec![s.as_str()],
                    toml::Value::Array(a) => {
                        if let Some(bad) = a.iter().find(|k| !k.is_str()) {
                            // Dropping it silently could leave the action with no key.
                            let quoted: Vec<String> = a
                                .iter()
                                .map(|k| match k.as_str() {
                                    Some(s) => format!("{s:?}"),
                                    None => format!("\"{}\"", toml_text(k)),
                                })
                                .collect();
                            return Err(format!(
                                "{section}.{name}: {} is not a key: keys are quoted strings, so write {name} = [{}]",
                                toml_text(bad),
                                quoted.join(", ")
                            ));
                        }
                        a.iter().filter_map(|k| k.as_str()).collect()
                    }
                    _ => return Err(format!("{section}.{name} must be a key or a list of keys")),
                };
                let parsed = list
                    .iter()
                    .map(|k| Key::parse(k))
                    .collect::<Result<Vec<_>, _>>()?;
                self.sections.entry(ctx).or_default().insert(action, parsed);
            }
        }
        Ok(())
    }

    /// Where the export key writes figures, if the key map's `[export] folder` says.
    pub fn figures(&self) -> Option<&Path> {
        self.figures.as_deref()
    }

    /// The action bound to `key` in the first of `contexts` that binds it.
    pub fn lookup(&self, contexts: &[Context], key: Key) -> Option<Command> {
        contexts.iter().find_map(|c| {
            self.sections
                .get(c)?
                .iter()
                .find(|(_, keys)| keys.contains(&key))
                .map(|(a, _)| *a)
        })
    }

    /// The keys bound to `action` in `ctx`.
    pub fn keys(&self, ctx: Context, action: Command) -> &[Key] {
        self.sections
            .get(&ctx)
            .and_then(|s| s.get(&action))
            .map_or(&[], Vec::as_slice)
    }

    /// The keys of `action` in `ctx` as text, e.g. `←/h/,`.
    pub fn describe(&self, ctx: Context, action: Command) -> String {
        let keys: Vec<String> = self
            .keys(ctx, action)
            .iter()
            .map(ToString::to_string)
            .collect();
        keys.join("/")
    }

    /// Every binding of `ctx` that does its action when keys are looked up in `contexts`,
    /// in help order: a key an earlier context takes for something else (`q` bound to STOP
    /// while annotating) is not offered for what it no longer does.
    pub(crate) fn bindings(&self, ctx: Context, contexts: &[Context]) -> Vec<(Command, String)> {
        Command::ALL
            .iter()
            .filter_map(|&a| {
                let live = self.live_keys(contexts, a);
                let keys: Vec<String> = self
                    .keys(ctx, a)
                    .iter()
                    .filter(|k| live.contains(k))
                    .map(ToString::to_string)
                    .collect();
                (!keys.is_empty()).then(|| (a, keys.join("/")))
            })
            .collect()
    }
}

/// A TOML value that is not a string, as it was written (near enough to recognise).
fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => x.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(_) => "a list".into(),
        toml::Value::Table(_) => "a table".into(),
    }
}

fn user_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("agrivln").join("keys.toml"))
}

/// `[export] folder = "DIR"`: a leading `~/` is the home folder, a relative folder is taken
/// from where the viewer is started.
fn export_folder(v: &toml::Value) -> Result<PathBuf, String> {
    let t = v
        .as_table()
        .ok_or("[export] must be a table: folder = \"DIR\"")?;
    if let Some(k) = t.keys().find(|k| *k != "folder") {
        return Err(format!(
            "unknown key {k:?} in [export]: the only one is folder = \"DIR\""
        ));
    }
    let dir = t
        .get("folder")
        .ok_or("[export] needs folder = \"DIR\"")?
        .as_str()
        .ok_or("export.folder must be a quoted path, e.g. folder = \"~/paper/figures\"")?;
    if dir.trim().is_empty() {
        return Err("export.folder is empty: give a folder, e.g. folder = \"figures\"".into());
    }
    let rest = if dir == "~" {
        Some("")
    } else {
        dir.strip_prefix("~/")
    };
    Ok(match (rest, std::env::var_os("HOME")) {
        (Some(rest), Some(home)) => PathBuf::from(home).join(rest),
        _ => PathBuf::from(dir),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(code: KeyCode, m: KeyModifiers) -> Key {
        Key::from_event(&KeyEvent::new(code, m)).unwrap()
    }

    #[test]
    fn defaults_follow_the_conventions() {
        let m = KeyMap::defaults();
        let ep = [Context::Episode, Context::Global];
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Right, KeyModifiers::NONE)),
            Some(Command::StepForward)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('l'), KeyModifiers::NONE)),
            Some(Command::StepForward)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char(' '), KeyModifiers::NONE)),
            Some(Command::PlayPause)
        );
        // Terminals may or may not report SHIFT with an upper-case letter.
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('G'), KeyModifiers::SHIFT)),
            Some(Command::Last)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('G'), KeyModifiers::NONE)),
            Some(Command::Last)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('c'), KeyModifiers::CONTROL)),
            Some(Command::Quit)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('?'), KeyModifiers::NONE)),
            Some(Command::Help)
        );
        let cur = [Context::Cursor, Context::Episode, Context::Global];
        assert_eq!(
            m.lookup(&cur, ev(KeyCode::Left, KeyModifiers::NONE)),
            Some(Command::CursorLeft)
        );
        assert_eq!(
            m.lookup(&cur, ev(KeyCode::Char(','), KeyModifiers::NONE)),
            Some(Command::StepBack)
        );
    }

    #[test]
    fn overrides_replace_one_action() {
        let m = KeyMap::with_overrides("[episode]\nstep_forward = [\"ctrl+f\", \"shift+right\"]\n")
            .unwrap();
        let ep = [Context::Episode];
        assert_eq!(m.lookup(&ep, ev(KeyCode::Right, KeyModifiers::NONE)), None);
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Char('f'), KeyModifiers::CONTROL)),
            Some(Command::StepForward)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Right, KeyModifiers::SHIFT)),
            Some(Command::StepForward)
        );
        assert_eq!(
            m.lookup(&ep, ev(KeyCode::Left, KeyModifiers::NONE)),
            Some(Command::StepBack)
        );
        assert_eq!(
            m.describe(Context::Episode, Command::StepForward),
            "ctrl+f/shift+→"
        );
    }

    #[test]
    fn the_export_folder_comes_from_the_key_map() {
        assert_eq!(KeyMap::defaults().figures(), None);
        let m = KeyMap::with_overrides("[export]\nfolder = \"paper/figs\"\n").unwrap();
        assert_eq!(m.figures(), Some(Path::new("paper/figs")));
        if let Some(home) = std::env::var_os("HOME") {
            let m = KeyMap::with_overrides("[export]\nfolder = \"~/figs\"\n").unwrap();
            assert_eq!(
                m.figures(),
                Some(PathBuf::from(home).join("figs").as_path())
            );
        }
        for (text, says) in [
            ("[export]\nfolder = 3\n", "quoted path"),
            ("[export]\nfolder = \"\"\n", "is empty"),
            ("[export]\ndir = \"x\"\n", "unknown key \"dir\" in [export]"),
            ("export = 1\n", "[export] must be a table"),
        ] {
            let e = KeyMap::with_overrides(text).unwrap_err();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        assert!(
            KeyMap::with_overrides("[episod]\n")
                .unwrap_err()
                .contains("episod")
        );
        assert!(
            KeyMap::with_overrides("[episode]\nfly = [\"x\"]\n")
                .unwrap_err()
                .contains("fly")
        );
        assert!(
            KeyMap::with_overrides("[episode]\nzoom = [\"hyper+x\"]\n")
                .unwrap_err()
                .contains("hyper+x")
        );
    }

    #[test]
    fn the_shipped_map_loads_and_quits_everywhere() {
        let m = KeyMap::defaults();
        m.validate().unwrap();
        for ctx in Context::ALL {
            let quit = m.live_keys(ctx.stack(), Command::Quit);
            assert!(quit.contains(&Key::CTRL_C), "{}: {quit:?}", ctx.name());
        }
        assert_eq!(
            m.describe_live(Context::Annotate.stack(), Command::Quit),
            "q/ctrl+c"
        );
    }

    #[test]
    fn a_map_with_no_way_to_quit_is_refused() {
        let e = KeyMap::with_overrides("[global]\nquit = []\n").unwrap_err();
        assert_eq!(
            e,
            "global.quit lists no key, so nothing would quit the viewer: give it at least one, e.g. quit = [\"q\", \"ctrl+c\"]"
        );
        // Every quit key taken by an action of a section looked up first.
        let e = KeyMap::with_overrides("[global]\nquit = [\"q\"]\n[annotate]\nstop = [\"q\"]\n")
            .unwrap_err();
        assert_eq!(
            e,
            "annotate.stop takes \"q\" from global.quit, so no key would quit in [annotate]: bind quit to a key [annotate] leaves free, or stop to another key"
        );
        // While annotating with the cursor on, the cursor's keys and annotation's are looked
        // up together: each may take one quit key, but not both between them.
        let e = KeyMap::with_overrides(
            "[global]\nquit = [\"q\", \"Q\"]\n[cursor]\nunmark = [\"q\"]\n[annotate]\nstop = [\"Q\"]\n",
        )
        .unwrap_err();
        assert!(
            e.starts_with(
                "cursor.unmark takes \"q\" from global.quit, so no key would quit in [cursor]"
            ),
            "{e}"
        );
        // Taking one of them leaves the other, and Ctrl-C quits whatever it is bound to.
        let m = KeyMap::with_overrides("[annotate]\nstop = [\"q\"]\n").unwrap();
        assert_eq!(
            m.describe_live(Context::Annotate.stack(), Command::Quit),
            "ctrl+c"
        );
        assert_eq!(
            m.describe_live(Context::Browser.stack(), Command::Quit),
            "q/ctrl+c"
        );
        let m = KeyMap::with_overrides(
            "[global]\nquit = [\"ctrl+c\"]\n[annotate]\nzoom = [\"ctrl+c\"]\n",
        )
        .unwrap();
        assert_eq!(
            m.describe_live(Context::Annotate.stack(), Command::Quit),
            "ctrl+c"
        );
        assert!(
            m.live_keys(Context::Annotate.stack(), Command::Zoom)
                .is_empty()
        );
    }

    #[test]
    fn keys_that_are_not_strings_are_refused() {
        let e = KeyMap::with_overrides("[global]\nquit = [1, 2]\n").unwrap_err();
        assert_eq!(
            e,
            "global.quit: 1 is not a key: keys are quoted strings, so write quit = [\"1\", \"2\"]"
        );
        let e = KeyMap::with_overrides("[annotate]\nforward = [\"w\", true]\n").unwrap_err();
        assert!(e.starts_with("annotate.forward: true is not a key"), "{e}");
        assert!(e.ends_with("forward = [\"w\", \"true\"]"), "{e}");
    }

    #[test]
    fn one_key_for_two_actions_in_a_section_is_refused() {
        let e = KeyMap::with_overrides("[global]\nhelp = [\"q\"]\n").unwrap_err();
        assert_eq!(
            e,
            "global.quit and global.help both bind \"q\": a key does one thing in a section, so remove it from one of them"
        );
        let e = KeyMap::with_overrides("[episode]\nzoom = [\"l\"]\n").unwrap_err();
        assert!(
            e.contains("episode.step_forward") && e.contains("episode.zoom"),
            "{e}"
        );
        // The same key in two sections is what sections are for.
        KeyMap::with_overrides("[annotate]\nzoom = [\"l\"]\n").unwrap();
    }

    #[test]
    fn a_refused_file_is_one_sentence_naming_it() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("keys.toml");
        std::fs::write(&p, "[global]\nquit = [1, 2]\n").unwrap();
        let e = KeyMap::load(Some(&p)).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: bad key map: global.quit: 1 is not a key: keys are quoted strings, so write quit = [\"1\", \"2\"]",
                p.display()
            )
        );
        assert_eq!(e.lines().count(), 1);
    }
}
