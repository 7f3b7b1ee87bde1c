//! Who wrote an episode's steps: the host, the batch job and the model endpoint, kept in its
//! run_status.json (crates/core/src/run/status.rs). run.json holds one endpoint for a whole
//! run, while the shards of a cluster run each have their own node, job and server; this is
//! where each episode says which ones made it.

use serde::{Deserialize, Serialize};

use super::endpoint::public_endpoint;

/// How many writers an episode keeps, the latest ones: an episode resumed again and again
/// must not grow its status file without end.
pub const KEPT: usize = 16;

/// One process that wrote steps of an episode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Writer {
    /// The machine's host name.
    pub host: String,
    /// The batch job (Slurm: `ARRAYJOB_TASK` for an array task, else the job id).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub job: Option<String>,
    /// The model server the steps were asked of, in run.json's form (no user information,
    /// no query: never a key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub endpoint: Option<String>,
}

impl Writer {
    /// This process, asking `endpoint` (`None`: a method without a model server).
    pub fn this_process(endpoint: Option<&str>) -> Writer {
        Writer {
            host: crate::process::me().scope.host.clone(),
            job: batch_job(|name| std::env::var(name).ok()),
            endpoint: endpoint.map(public_endpoint),
        }
    }

    /// `host · job J · endpoint`, the parts it has.
    pub fn describe(&self) -> String {
        let mut parts = vec![self.host.clone()];
        if let Some(j) = &self.job {
            parts.push(format!("job {j}"));
        }
        if let Some(e) = &self.endpoint {
            parts.push(e.clone());
        }
        parts.join(" · ")
    }
}

/// The batch job this process runs in, from the scheduler's variables as `var` reads them:
/// Slurm's `SLURM_ARRAY_JOB_ID_SLURM_ARRAY_TASK_ID` for an array task (what `squeue` and
/// `sacct` show), else `SLURM_JOB_ID`; `None` outside a job.
pub fn batch_job(var: impl Fn(&str) -> Option<String>) -> Option<String> {
    let get = |name: &str| {
        var(name)
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
    };
    match (get("SLURM_ARRAY_JOB_ID"), get("SLURM_ARRAY_TASK_ID")) {
        (Some(job), Some(task)) => Some(format!("{job}_{task}")),
        _ => get("SLURM_JOB_ID"),
    }
}

/// Adds `w` to an episode's writers unless it is the last one already, keeping the latest
/// [`KEPT`].
pub fn record(list: &mut Vec<Writer>, w: &Writer) {
    if list.last() != Some(w) {
        list.push(w.clone());
    }
    if list.len() > KEPT {
        list.drain(..list.len() - KEPT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| {
            pairs
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
        }
    }

    #[test]
    fn the_job_is_the_array_task_else_the_job() {
        let array = [
            ("SLURM_JOB_ID", "79"),
            ("SLURM_ARRAY_JOB_ID", "77"),
            ("SLURM_ARRAY_TASK_ID", "2"),
        ];
        assert_eq!(batch_job(vars(&array)).as_deref(), Some("77_2"));
        assert_eq!(
            batch_job(vars(&[("SLURM_JOB_ID", " 4242\n")])).as_deref(),
            Some("4242")
        );
        // An array id without its task is not an array task.
        assert_eq!(
            batch_job(vars(&[
                ("SLURM_JOB_ID", "80"),
                ("SLURM_ARRAY_JOB_ID", "77")
            ]))
            .as_deref(),
            Some("80")
        );
        assert_eq!(batch_job(vars(&[("SLURM_JOB_ID", "")])), None);
        assert_eq!(batch_job(vars(&[])), None);
    }

    #[test]
    fn writers_are_kept_in_order_without_repeats_and_bounded() {
        let w = |host: &str| Writer {
            host: host.into(),
            job: None,
            endpoint: None,
        };
        let mut list = Vec::new();
        record(&mut list, &w("node1"));
        record(&mut list, &w("node1"));
        record(&mut list, &w("node2"));
        record(&mut list, &w("node1"));
        let hosts: Vec<&str> = list.iter().map(|w| w.host.as_str()).collect();
        assert_eq!(hosts, ["node1", "node2", "node1"]);
        for i in 0..40 {
            record(&mut list, &w(&format!("n{i}")));
        }
        assert_eq!(list.len(), KEPT);
        assert_eq!(list[0].host, format!("n{}", 40 - KEPT));
        assert_eq!(list[KEPT - 1].host, "n39");
    }

    #[test]
    fn the_endpoint_is_recorded_without_secrets() {
        let w = Writer::this_process(Some("https://user:secret@gpu1:8000/v1?api_key=k"));
        assert_eq!(w.endpoint.as_deref(), Some("https://gpu1:8000/v1"));
        assert!(!w.host.is_empty());
        let shown = Writer {
            host: "node1".into(),
            job: Some("77_2".into()),
            endpoint: Some("http://gpu1:11434".into()),
        };
        assert_eq!(shown.describe(), "node1 · job 77_2 · http://gpu1:11434");
    }
}
