//! Themes: flat TOML files of named colours (`themes/*.toml`), the only place the viewer
//! takes colours from (depth colours come from the colormap, which is data, not style).

use std::path::Path;

use ratatui::style::{Color, Modifier, Style};

use agrivln_core::fsio::{self, FileError};

/// The themes shipped in `themes/`, embedded so the binary needs no files.
pub(crate) const BUILTIN: [(&str, &str); 3] = [
    ("dark", include_str!("../../../themes/dark.toml")),
    ("light", include_str!("../../../themes/light.toml")),
    (
        "high-contrast",
        include_str!("../../../themes/high-contrast.toml"),
    ),
];

macro_rules! theme {
    ($( $(#[$m:meta])* $field:ident ),* $(,)?) => {
        /// Every colour the viewer uses, by role.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Theme {
            /// The theme's name.
            pub name: String,
            $( $(#[$m])* pub $field: Color, )*
        }

        /// The key names a theme file must hold, in file order.
        pub const KEYS: &[&str] = &[$(stringify!($field)),*];

        impl Theme {
            fn from_table(t: &toml::Table) -> Result<Theme, String> {
                for k in t.keys() {
                    if k != "name" && !KEYS.contains(&k.as_str()) {
                        return Err(format!("unknown key {k:?}; known keys: name, {}", KEYS.join(", ")));
                    }
                }
                let name = t.get("name").and_then(|v| v.as_str()).unwrap_or("custom").to_string();
                Ok(Theme {
                    name,
                    $( $field: color(t, stringify!($field))?, )*
                })
            }
        }
    };
}

theme! {
    /// Background of every panel.
    bg,
    /// Body text.
    fg,
    /// Secondary text (hints, units, empty states).
    dim,
    /// Panel borders.
    border,
    /// The border of the zoomed or focused panel.
    border_focus,
    /// Panel titles.
    title,
    /// Highlights: the episode id, the time key, key names in help.
    accent,
    /// Selected row background.
    selection_bg,
    /// Selected row text.
    selection_fg,
    /// Judge right, success.
    ok,
    /// Judge wrong, failure.
    bad,
    /// Warnings.
    warn,
    /// Errors shown inside panels.
    error,
    /// The misalignment cursor outline on the matrix, frame and depth map.
    cursor,
    /// The current-time cursor on the timeline.
    time_cursor,
    /// The label stop marker.
    label_stop,
    /// The predicted stop marker.
    pred_stop,
    /// The deviation window.
    deviation,
    /// `[FORWARD]` on the timeline.
    forward,
    /// `[LEFT ROTATE]`.
    left,
    /// `[RIGHT ROTATE]`.
    right,
    /// `[STOP]`.
    stop,
    /// `[WAIT]`.
    wait,
    /// Subtask pending.
    pending,
    /// Subtask doing.
    doing,
    /// Subtask done.
    done,
}

fn color(t: &toml::Table, key: &str) -> Result<Color, String> {
    let v = t
        .get(key)
        .ok_or_else(|| format!("missing key {key:?}"))?
        .as_str()
        .ok_or_else(|| format!("{key} must be a string like \"#1e1e2e\""))?;
    parse_color(v)
        .ok_or_else(|| format!("{key} = {v:?} is not a colour: expected \"#rrggbb\" or \"reset\""))
}

/// Parses `#rrggbb` or `reset`.
pub(crate) fn parse_color(s: &str) -> Option<Color> {
    if s.eq_ignore_ascii_case("reset") {
        return Some(Color::Reset);
    }
    let hex = s.strip_prefix('#')?;
    if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let n = u32::from_str_radix(hex, 16).ok()?;
    Some(Color::Rgb((n >> 16) as u8, (n >> 8) as u8, n as u8))
}

impl Theme {
    /// Parses a theme file's text.
    pub fn parse(text: &str) -> Result<Theme, String> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| e.message().to_string())?;
        Theme::from_table(&table)
    }

    /// A built-in theme by name.
    pub fn builtin(name: &str) -> Option<Theme> {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| Theme::parse(text).expect("built-in themes parse"))
    }

    /// The default theme (dark).
    pub fn default_theme() -> Theme {
        Theme::builtin("dark").expect("dark theme is built in")
    }

    /// `--theme NAME|PATH`: a built-in name, or a TOML file.
    pub fn load(spec: &str) -> Result<Theme, FileError> {
        if let Some(t) = Theme::builtin(spec) {
            return Ok(t);
        }
        let path = Path::new(spec);
        if !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(FileError::new(
                path,
                format!(
                    "is neither a built-in theme ({}) nor a theme file",
                    names.join(", ")
                ),
            ));
        }
        let text =
            String::from_utf8_lossy(&fsio::read_bytes(path, fsio::FileKind::Text)?).into_owned();
        Theme::parse(&text).map_err(|e| FileError::new(path, format!("bad theme: {e}")))
    }

    /// Body text on the panel background.
    pub fn base(&self) -> Style {
        Style::default().fg(self.fg).bg(self.bg)
    }

    /// Secondary text.
    pub(crate) fn dimmed(&self) -> Style {
        Style::default().fg(self.dim).bg(self.bg)
    }

    /// Text in colour `c` on the panel background.
    pub fn text(&self, c: Color) -> Style {
        Style::default().fg(c).bg(self.bg)
    }

    /// Bold text in colour `c`.
    pub fn strong(&self, c: Color) -> Style {
        self.text(c).add_modifier(Modifier::BOLD)
    }

    /// A selected row.
    pub fn selected(&self) -> Style {
        Style::default()
            .fg(self.selection_fg)
            .bg(self.selection_bg)
            .add_modifier(Modifier::BOLD)
    }

    /// The cursor colour as RGB, for drawing into images (graphics protocols). A theme whose
    /// cursor is `reset` gets its text colour, and magenta when that is `reset` too.
    pub fn cursor_rgb(&self) -> [u8; 3] {
        match (self.cursor, self.fg) {
            (Color::Rgb(r, g, b), _) | (_, Color::Rgb(r, g, b)) => [r, g, b],
            _ => [255, 0, 255],
        }
    }

    /// The colour of an action on the timeline.
    pub fn action(&self, a: agrivln_core::episode::Action) -> Color {
        use agrivln_core::episode::Action;
        match a {
            Action::Forward => self.forward,
            Action::LeftRotate => self.left,
            Action::RightRotate => self.right,
            Action::Stop => self.stop,
            Action::Wait => self.wait,
        }
    }
}

/// A terminal colour as RGB for drawing into images: RGB as is, the named ones as xterm
/// shows them, `fallback` for `reset` and indexed colours.
pub(crate) fn rgb_of(c: Color, fallback: [u8; 3]) -> [u8; 3] {
    match c {
        Color::Rgb(r, g, b) => [r, g, b],
        Color::Black => [0, 0, 0],
        Color::Red => [205, 0, 0],
        Color::Green => [0, 205, 0],
        Color::Yellow => [205, 205, 0],
        Color::Blue => [0, 0, 238],
        Color::Magenta => [205, 0, 205],
        Color::Cyan => [0, 205, 205],
        Color::Gray => [229, 229, 229],
        Color::DarkGray => [127, 127, 127],
        Color::LightRed => [255, 0, 0],
        Color::LightGreen => [0, 255, 0],
        Color::LightYellow => [255, 255, 0],
        Color::LightBlue => [92, 92, 255],
        Color::LightMagenta => [255, 0, 255],
        Color::LightCyan => [0, 255, 255],
        Color::White => [255, 255, 255],
        Color::Reset | Color::Indexed(_) => fallback,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_hold_every_key() {
        for (name, _) in BUILTIN {
            let t = Theme::builtin(name).unwrap();
            assert_eq!(t.name, name);
        }
    }

    #[test]
    fn bad_themes_name_the_key() {
        assert!(Theme::parse("bg = \"#000\"").unwrap_err().contains("bg"));
        let dark = BUILTIN[0].1.replace("fg = \"#d8dee9\"", "fg = \"blue\"");
        assert!(Theme::parse(&dark).unwrap_err().contains("fg"));
        let extra = format!("{}\nbogus = \"#000000\"\n", BUILTIN[0].1);
        assert!(Theme::parse(&extra).unwrap_err().contains("bogus"));
        assert_eq!(parse_color("#ff0080"), Some(Color::Rgb(255, 0, 128)));
    }
}
