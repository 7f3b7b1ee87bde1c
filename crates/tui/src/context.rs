//! Where a key is looked up: the key map's sections and the order they are searched in.
//! Apart from the key map so that an action can name one without depending on it.

/// Where a binding applies; the app asks in order cursor → episode/browser → global.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Context {
    /// Everywhere.
    Global,
    /// The episode list.
    Browser,
    /// The episode view.
    Episode,
    /// The episode view while the misalignment cursor is on.
    Cursor,
    /// Annotation mode (`agrivln annotate`).
    Annotate,
    /// The dashboard of the loaded runs.
    Dashboard,
}

impl Context {
    /// Every context, in file order.
    pub const ALL: [Context; 6] = [
        Context::Global,
        Context::Browser,
        Context::Episode,
        Context::Cursor,
        Context::Annotate,
        Context::Dashboard,
    ];

    /// The contexts of annotation mode while the cursor is on: the cursor's keys first,
    /// then annotation's (whose actions then wait: crates/tui/src/app/annotate.rs).
    pub(crate) const ANNOTATE_CURSOR: &'static [Context] =
        &[Context::Cursor, Context::Annotate, Context::Global];

    /// Every stack of contexts a key is looked up in, to check that each keeps a key
    /// that quits.
    pub(crate) const STACKS: [&'static [Context]; 7] = [
        Context::Global.stack(),
        Context::Browser.stack(),
        Context::Episode.stack(),
        Context::Cursor.stack(),
        Context::Annotate.stack(),
        Context::Dashboard.stack(),
        Context::ANNOTATE_CURSOR,
    ];

    /// The contexts a key is looked up in when `self` is the innermost, most specific
    /// first (what `Mode::contexts` gives in crates/tui/src/mode.rs).
    pub(crate) const fn stack(self) -> &'static [Context] {
        match self {
            Context::Global => &[Context::Global],
            Context::Browser => &[Context::Browser, Context::Global],
            Context::Episode => &[Context::Episode, Context::Global],
            Context::Cursor => &[Context::Cursor, Context::Episode, Context::Global],
            Context::Annotate => &[Context::Annotate, Context::Global],
            Context::Dashboard => &[Context::Dashboard, Context::Global],
        }
    }

    /// The section name in key map files.
    /// Where its bindings work, as the status line says it.
    pub fn place(self) -> &'static str {
        match self {
            Context::Global => "everywhere",
            Context::Browser => "in the episode browser",
            Context::Episode => "in an episode",
            Context::Cursor => "while the cursor is on (c)",
            Context::Annotate => "while annotating",
            Context::Dashboard => "on the dashboard",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Context::Global => "global",
            Context::Browser => "browser",
            Context::Episode => "episode",
            Context::Cursor => "cursor",
            Context::Annotate => "annotate",
            Context::Dashboard => "dashboard",
        }
    }
}
