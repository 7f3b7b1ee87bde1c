//! `agrivln marks`: say where a named object is on a frame of an episode without label
//! maps, so that `misalign` can check the claims about it (crates/claims/src/marks.rs).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use agrivln_claims::marks::{DEFAULT_FOLDER, EpisodeMarks, Mark, Marker};
use agrivln_core::episode::{Dataset, Episode, EpisodeId, TimeKey};

/// Arguments of `agrivln marks`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Marks are kept one file per episode in the marks folder (default:
DATASET/.agrivln-marks, hidden, so the dataset reads as before; the A2A files
are never changed), written whole and atomically. `misalign --dataset DATASET`
reads them for every episode that has no label maps: a claim about a marked
object that cites none of its cells is an object mismatch.

Cells are (row,col) counted from 1, row first, as misalign and the viewer
write them, on the matrix the run's model was sent (16x9 unless the run says
otherwise). A box is four fractions of the frame, x0,y0,x1,y1 from the
top-left corner, and means every cell whose sampled pixel lies inside it, at
any matrix size.

Examples:
  agrivln marks add episodes farm_1 \"2'4\" \"the crate\" --cells 5,1 5,2 6,1
  agrivln marks add episodes farm_1 \"2'4\" \"the farmer\" --target \\
      --box 0.42,0.30,0.58,0.95
  agrivln marks list episodes
  agrivln marks remove episodes farm_1 \"2'4\" \"the crate\"")]
pub struct MarksArgs {
    #[command(subcommand)]
    pub what: MarksCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum MarksCommand {
    /// Mark an object on a frame (replacing its earlier mark on that frame).
    Add(AddArgs),
    /// List the marks of the dataset (or of the episodes given).
    List(ListArgs),
    /// Remove the marks of an object on a frame.
    Remove(RemoveArgs),
}

/// Where the marks are.
#[derive(Debug, clap::Args)]
pub struct Folder {
    /// The marks folder, instead of DATASET/.agrivln-marks.
    #[arg(long, value_name = "DIR")]
    pub marks: Option<PathBuf>,
}

impl Folder {
    fn resolve(&self, dataset: &Path) -> PathBuf {
        self.marks
            .clone()
            .unwrap_or_else(|| default_folder(dataset))
    }
}

/// The marks folder of a dataset when none is given: beside its episodes (so for a dataset
/// given as one episode folder, beside that folder), where the viewer and the figures look.
pub(crate) fn default_folder(dataset: &Path) -> PathBuf {
    match Dataset::discover(dataset) {
        Ok((d, _)) if d.episodes.len() == 1 && d.episodes[0].dir == d.root => {
            agrivln_claims::marks::default_folder(&d.root)
        }
        _ => dataset.join(DEFAULT_FOLDER),
    }
}

#[derive(Debug, clap::Args)]
pub struct AddArgs {
    /// The dataset folder.
    pub dataset: PathBuf,
    /// The episode, `{place}_{id}`.
    pub episode: EpisodeId,
    /// The frame's time key (`2'4`).
    pub time: TimeKey,
    /// The object as a thought names it (`the crate`).
    pub object: String,
    /// Cells ROW,COL counted from 1.
    #[arg(long, value_name = "ROW,COL", num_args = 1.., value_parser = parse_cell, required_unless_present = "bbox", conflicts_with = "bbox")]
    pub cells: Vec<[usize; 2]>,
    /// A box X0,Y0,X1,Y1 in fractions of the frame.
    #[arg(long = "box", value_name = "X0,Y0,X1,Y1", value_parser = parse_box)]
    pub bbox: Option<[f64; 4]>,
    /// The object is the instruction's destination.
    #[arg(long)]
    pub target: bool,
    #[command(flatten)]
    pub folder: Folder,
}

#[derive(Debug, clap::Args)]
pub struct ListArgs {
    /// The dataset folder.
    pub dataset: PathBuf,
    /// Only these episodes.
    pub episodes: Vec<EpisodeId>,
    #[command(flatten)]
    pub folder: Folder,
}

#[derive(Debug, clap::Args)]
pub struct RemoveArgs {
    /// The dataset folder.
    pub dataset: PathBuf,
    pub episode: EpisodeId,
    pub time: TimeKey,
    pub object: String,
    #[command(flatten)]
    pub folder: Folder,
}

fn parse_cell(s: &str) -> Result<[usize; 2], String> {
    let bad = || format!("{s:?} is no cell; write ROW,COL counted from 1, like 5,12");
    let (r, c) = s.split_once(',').ok_or_else(bad)?;
    let (r, c): (usize, usize) = (
        r.trim().parse().map_err(|_| bad())?,
        c.trim().parse().map_err(|_| bad())?,
    );
    if r == 0 || c == 0 {
        return Err(format!(
            "{s:?} counts from 0; cells count from 1, row first"
        ));
    }
    Ok([r, c])
}

fn parse_box(s: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is no box; write X0,Y0,X1,Y1 as fractions of the frame"))?;
    match v[..] {
        [x0, y0, x1, y1] if v.iter().all(|f| (0.0..=1.0).contains(f)) && x0 < x1 && y0 < y1 => {
            Ok([x0, y0, x1, y1])
        }
        _ => Err(format!(
            "{s:?} is no box; write X0,Y0,X1,Y1 as fractions of the frame (0 to 1) with X0 < X1 and Y0 < Y1"
        )),
    }
}

/// The episode `id` of the dataset, loaded, so that a mark names a frame it has.
fn episode(dataset: &Path, id: EpisodeId) -> anyhow::Result<Episode> {
    let (d, _) = Dataset::discover(dataset)?;
    let Some(e) = d.episodes.iter().find(|e| e.id == id) else {
        bail!(
            "{}: has no episode {id}; `agrivln check {}` lists its episodes",
            dataset.display(),
            dataset.display()
        );
    };
    Ok(Episode::load(e.id, &e.dir)
        .with_context(|| format!("{}", e.dir.display()))?
        .0)
}

/// Runs the command.
pub fn run(a: MarksArgs) -> anyhow::Result<ExitCode> {
    match a.what {
        MarksCommand::Add(a) => {
            let ep = episode(&a.dataset, a.episode)?;
            if !ep.step_keys().contains(&a.time) {
                bail!(
                    "{}: has no frame at {} (its frames run {} to {}); give a time key of one of its frames",
                    ep.dir.display(),
                    a.time,
                    ep.step_keys().first().map_or("–".into(), |k| k.to_string()),
                    ep.step_keys().last().map_or("–".into(), |k| k.to_string())
                );
            }
            let folder = a.folder.resolve(&a.dataset);
            let mut marks = EpisodeMarks::load(&folder, a.episode)?
                .unwrap_or_else(|| EpisodeMarks::new(a.episode));
            marks.put(Mark {
                time: a.time.to_string(),
                object: a.object.trim().to_string(),
                target: a.target,
                cells: a.cells,
                bbox: a.bbox,
                absent: false,
                by: Marker::Human,
            });
            let path = marks.save(&folder)?;
            agrivln_core::say!(
                "{}: {} marked at {} ({} mark{} in the file){}",
                path.display(),
                a.object.trim(),
                a.time,
                marks.marks.len(),
                if marks.marks.len() == 1 { "" } else { "s" },
                if ep.is_synthetic() {
                    "; this episode has label maps, which misalign checks instead"
                } else {
                    ""
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        MarksCommand::Remove(a) => {
            let folder = a.folder.resolve(&a.dataset);
            let Some(mut marks) = EpisodeMarks::load(&folder, a.episode)? else {
                bail!(
                    "{}: not found, so {} has no marks to remove",
                    EpisodeMarks::path(&folder, a.episode).display(),
                    a.episode
                );
            };
            let n = marks.remove(a.time, &a.object);
            if n == 0 {
                bail!(
                    "{}: has no mark of {:?} at {}; `agrivln marks list {}` shows them",
                    EpisodeMarks::path(&folder, a.episode).display(),
                    a.object,
                    a.time,
                    a.dataset.display()
                );
            }
            let path = marks.save(&folder)?;
            agrivln_core::say!(
                "{}: {n} mark{} removed",
                path.display(),
                if n == 1 { "" } else { "s" }
            );
            Ok(ExitCode::SUCCESS)
        }
        MarksCommand::List(a) => {
            let folder = a.folder.resolve(&a.dataset);
            let ids: Vec<EpisodeId> = if a.episodes.is_empty() {
                Dataset::discover(&a.dataset)?
                    .0
                    .episodes
                    .iter()
                    .map(|e| e.id)
                    .collect()
            } else {
                a.episodes
            };
            let mut n = 0;
            for id in ids {
                let Some(m) = EpisodeMarks::load(&folder, id)? else {
                    continue;
                };
                for k in &m.marks {
                    n += 1;
                    let place = match k.bbox {
                        _ if k.absent => "not in view".to_string(),
                        Some([x0, y0, x1, y1]) => format!("box {x0},{y0},{x1},{y1}"),
                        None => k
                            .cells
                            .iter()
                            .map(|[r, c]| format!("({r},{c})"))
                            .collect::<Vec<_>>()
                            .join(" "),
                    };
                    let by = k.by.who();
                    agrivln_core::outln!(
                        "{id}\t{}\t{}{}\t{place}\t{by}",
                        k.time,
                        agrivln_core::text::visible(&k.object),
                        if k.target { " (target)" } else { "" }
                    );
                }
            }
            if n == 0 {
                agrivln_core::say!("{}: no marks", folder.display());
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
