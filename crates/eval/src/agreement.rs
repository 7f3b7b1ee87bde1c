//! Agreement between two runs step by step: raw agreement and Cohen's kappa, for comparing
//! annotators with each other or with a model.

use serde::Serialize;

use agrivln_core::episode::{Action, EpisodeId, TimeKey};
use agrivln_core::run::PredictionCore;

/// The categories compared: the four model actions, plus "other" for null or unknown.
const CATEGORIES: usize = 5;

fn category(action: Option<&str>) -> usize {
    match action.and_then(Action::from_file_str) {
        Some(Action::Forward) => 0,
        Some(Action::LeftRotate) => 1,
        Some(Action::RightRotate) => 2,
        Some(Action::Stop) => 3,
        _ => 4,
    }
}

/// Category names in table order.
pub(crate) const CATEGORY_NAMES: [&str; CATEGORIES] = [
    "[FORWARD]",
    "[LEFT ROTATE]",
    "[RIGHT ROTATE]",
    "[STOP]",
    "other",
];

/// Agreement over the steps both runs predicted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// Episodes both runs have.
    pub episodes: usize,
    /// Steps (time keys) both runs predicted.
    pub steps: usize,
    /// Share of those steps with the same action.
    pub agreement: f64,
    /// Cohen's kappa: agreement corrected for chance; `None` when chance agreement is 1.
    pub kappa: Option<f64>,
    /// Confusion counts: `confusion[a][b]` = steps where run A said a and run B said b.
    pub confusion: [[usize; CATEGORIES]; CATEGORIES],
}

/// Pairs the predictions of two runs by episode and time key (the first prediction at a key
/// wins) and measures how often they agree.
pub fn agreement(pairs: &[(EpisodeId, &[PredictionCore], &[PredictionCore])]) -> Agreement {
    let mut confusion = [[0usize; CATEGORIES]; CATEGORIES];
    for (_, a, b) in pairs {
        let index = |preds: &[PredictionCore]| {
            let mut m = std::collections::BTreeMap::new();
            for p in preds {
                if let Ok(k) = p.time.parse::<TimeKey>() {
                    m.entry(k).or_insert_with(|| category(p.action.as_deref()));
                }
            }
            m
        };
        let (ia, ib) = (index(a), index(b));
        for (k, ca) in &ia {
            if let Some(cb) = ib.get(k) {
                confusion[*ca][*cb] += 1;
            }
        }
    }
    let n: usize = confusion.iter().flatten().sum();
    let agree: usize = (0..CATEGORIES).map(|i| confusion[i][i]).sum();
    let po = if n > 0 { agree as f64 / n as f64 } else { 0.0 };
    let pe: f64 = if n > 0 {
        (0..CATEGORIES)
            .map(|i| {
                let row: usize = confusion[i].iter().sum();
                let col: usize = (0..CATEGORIES).map(|j| confusion[j][i]).sum();
                (row as f64 / n as f64) * (col as f64 / n as f64)
            })
            .sum()
    } else {
        1.0
    };
    Agreement {
        episodes: pairs.len(),
        steps: n,
        agreement: po,
        kappa: (pe < 1.0).then(|| (po - pe) / (1.0 - pe)),
        confusion,
    }
}

/// A plain-text report of an agreement.
pub fn render(a: &Agreement, name_a: &str, name_b: &str) -> String {
    let mut out = format!(
        "{name_a} vs {name_b}: {} episodes, {} common steps\nagreement {:.3} · Cohen's kappa {}\n\n",
        a.episodes,
        a.steps,
        a.agreement,
        a.kappa
            .map_or("– (one category only)".to_string(), |k| format!("{k:.3}"))
    );
    let w = CATEGORY_NAMES.iter().map(|s| s.len()).max().unwrap_or(8);
    out.push_str(&format!(
        "{:<w$}  (rows: {name_a}, columns: {name_b})\n",
        ""
    ));
    out.push_str(&format!("{:<w$}", ""));
    for c in CATEGORY_NAMES {
        out.push_str(&format!(" {c:>w$}"));
    }
    out.push('\n');
    for (i, r) in CATEGORY_NAMES.iter().enumerate() {
        out.push_str(&format!("{r:<w$}"));
        for j in 0..CATEGORIES {
            out.push_str(&format!(" {:>w$}", a.confusion[i][j]));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preds(actions: &[&str]) -> Vec<PredictionCore> {
        actions
            .iter()
            .enumerate()
            .map(|(i, a)| PredictionCore {
                time: TimeKey::from_step(i).to_string(),
                action: (!a.is_empty()).then(|| format!("[{a}]")),
                judge: None,
            })
            .collect()
    }

    #[test]
    fn kappa_by_hand() {
        // A: F F F F L L S S ; B: F F F L L L S F.
        // Agree 6/8 = 0.75. Marginals A: F 4, L 2, S 2; B: F 4, L 3, S 1.
        // pe = (4·4 + 2·3 + 2·1) / 64 = 24/64 = 0.375 → κ = (0.75 − 0.375) / 0.625 = 0.6.
        let a = preds(&[
            "FORWARD",
            "FORWARD",
            "FORWARD",
            "FORWARD",
            "LEFT ROTATE",
            "LEFT ROTATE",
            "STOP",
            "STOP",
        ]);
        let b = preds(&[
            "FORWARD",
            "FORWARD",
            "FORWARD",
            "LEFT ROTATE",
            "LEFT ROTATE",
            "LEFT ROTATE",
            "STOP",
            "FORWARD",
        ]);
        let id: EpisodeId = "farm_1".parse().unwrap();
        let r = agreement(&[(id, &a, &b)]);
        assert_eq!(r.steps, 8);
        assert!((r.agreement - 0.75).abs() < 1e-12);
        assert!((r.kappa.unwrap() - 0.6).abs() < 1e-12);
        assert_eq!(r.confusion[0][1], 1);
        assert_eq!(r.confusion[3][0], 1);
    }

    #[test]
    fn only_common_steps_count_and_null_is_other() {
        let a = preds(&["FORWARD", "", "FORWARD"]);
        let b = preds(&["FORWARD", ""]);
        let id: EpisodeId = "farm_1".parse().unwrap();
        let r = agreement(&[(id, &a, &b)]);
        assert_eq!(r.steps, 2);
        assert_eq!(r.agreement, 1.0);
        // Two categories used equally: pe = 0.5, κ = 1.
        assert_eq!(r.kappa, Some(1.0));
        let r = agreement(&[(id, &preds(&["FORWARD"]), &preds(&["FORWARD"]))]);
        assert_eq!(r.kappa, None, "one category only: kappa undefined");
    }
}
