//! The evaluation constants and the protocol choice.

/// Which rules the stop scan and NE follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Exactly the reference: a STOP before 2.0 s or after the label stop is not seen, and
    /// `no_stop` scores NE 0.
    #[default]
    A2a,
    /// The reference's quirks fixed: a STOP is seen at any step, and `no_stop` is scored with
    /// the forward path that remains as NE.
    Strict,
}

/// The constants of docs/a2a-format.md, "Evaluation protocol".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Seconds between steps.
    pub interval: f64,
    /// Width τ of the accuracy window in seconds; the scan starts at τ / 2.
    pub window: f64,
    /// Robot speed in m/s, used when the path length is unknown.
    pub speed: f64,
    /// NE below this is a success.
    pub success_radius: f64,
    /// Window accuracy below this is a deviation.
    pub accuracy: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            interval: 0.2,
            window: 4.0,
            speed: 1.3,
            success_radius: 2.0,
            accuracy: 0.5,
        }
    }
}
