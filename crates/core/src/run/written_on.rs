//! One line saying where a run's episodes were written, from the writers their
//! run_status.json files name (crates/core/src/run/writer.rs): hosts with their episode
//! counts, the batch jobs (array tasks as ranges) and the endpoints. Kept short for a run
//! spread over many nodes: the few most used, then how many more.

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::status::RunStatus;
use super::writer::Writer;

/// How many hosts, jobs or endpoints are named before "and N more".
const SHOWN: usize = 4;

/// `written on node1 (24 episodes), node2 (24); jobs 77_1–77_4; endpoints …` for the
/// episode folders `dirs`; `None` when none of them names a writer (the reference tools'
/// folders, earlier versions'). A status that cannot be read names none.
pub fn written_on(dirs: &[PathBuf]) -> Option<String> {
    use rayon::prelude::*;
    let lists: Vec<Vec<Writer>> = dirs
        .par_iter()
        .map(|d| {
            RunStatus::load(d)
                .ok()
                .flatten()
                .map(|s| s.written_by)
                .unwrap_or_default()
        })
        .collect();
    summary(&lists)
}

/// [`written_on`] of the episodes' writer lists.
pub fn summary(episodes: &[Vec<Writer>]) -> Option<String> {
    let mut hosts: BTreeMap<&str, usize> = BTreeMap::new();
    let mut jobs: Vec<&str> = Vec::new();
    let mut endpoints: BTreeMap<&str, usize> = BTreeMap::new();
    let mut unrecorded = 0;
    for list in episodes {
        if list.is_empty() {
            unrecorded += 1;
        }
        let mut seen_hosts: Vec<&str> = list.iter().map(|w| w.host.as_str()).collect();
        seen_hosts.sort_unstable();
        seen_hosts.dedup();
        for h in seen_hosts {
            *hosts.entry(h).or_default() += 1;
        }
        let mut seen_eps: Vec<&str> = list.iter().filter_map(|w| w.endpoint.as_deref()).collect();
        seen_eps.sort_unstable();
        seen_eps.dedup();
        for e in seen_eps {
            *endpoints.entry(e).or_default() += 1;
        }
        jobs.extend(list.iter().filter_map(|w| w.job.as_deref()));
    }
    if hosts.is_empty() {
        return None;
    }
    let hosts = by_use(hosts);
    let named: Vec<String> = hosts
        .iter()
        .enumerate()
        .map(|(i, (h, n))| match (i, *n) {
            (0, 1) => format!("{h} (1 episode)"),
            (0, n) => format!("{h} ({n} episodes)"),
            (_, n) => format!("{h} ({n})"),
        })
        .collect();
    let mut parts = vec![format!("written on {}", shortened(named))];
    let jobs = job_ranges(jobs);
    if !jobs.is_empty() {
        let one = jobs.len() == 1 && !jobs[0].contains('–');
        parts.push(format!(
            "{} {}",
            if one { "job" } else { "jobs" },
            shortened(jobs)
        ));
    }
    if !endpoints.is_empty() {
        let eps: Vec<String> = by_use(endpoints).into_iter().map(|(e, _)| e).collect();
        parts.push(format!(
            "{} {}",
            if eps.len() == 1 {
                "endpoint"
            } else {
                "endpoints"
            },
            shortened(eps)
        ));
    }
    if unrecorded > 0 {
        parts.push(format!(
            "{unrecorded} episode{} no writer (an earlier agrivln or the reference tools wrote {})",
            if unrecorded == 1 { " names" } else { "s name" },
            if unrecorded == 1 { "it" } else { "them" }
        ));
    }
    Some(parts.join("; "))
}

/// Most used first, then by name.
fn by_use(counts: BTreeMap<&str, usize>) -> Vec<(String, usize)> {
    let mut v: Vec<(String, usize)> = counts
        .into_iter()
        .map(|(k, n)| (k.to_string(), n))
        .collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    v
}

/// The first [`SHOWN`] items, then "and N more".
fn shortened(items: Vec<String>) -> String {
    if items.len() <= SHOWN {
        return items.join(", ");
    }
    format!(
        "{} and {} more",
        items[..SHOWN].join(", "),
        items.len() - SHOWN
    )
}

/// The distinct jobs, each array's consecutive tasks as one range (`77_1–77_4`), arrays and
/// plain jobs in numeric order where they are numbers.
fn job_ranges(jobs: Vec<&str>) -> Vec<String> {
    let mut arrays: BTreeMap<(u64, &str), Vec<u64>> = BTreeMap::new();
    let mut plain: Vec<&str> = Vec::new();
    for j in jobs {
        match j
            .rsplit_once('_')
            .and_then(|(a, t)| Some((a, t.parse::<u64>().ok()?)))
        {
            Some((array, task)) => arrays
                .entry((numeric(array), array))
                .or_default()
                .push(task),
            None => plain.push(j),
        }
    }
    plain.sort_by_key(|j| (numeric(j), j.to_string()));
    plain.dedup();
    let mut out: Vec<String> = Vec::new();
    for ((_, array), mut tasks) in arrays {
        tasks.sort_unstable();
        tasks.dedup();
        let mut i = 0;
        while i < tasks.len() {
            let mut end = i;
            while end + 1 < tasks.len() && tasks[end + 1] == tasks[end] + 1 {
                end += 1;
            }
            out.push(if end == i {
                format!("{array}_{}", tasks[i])
            } else {
                format!("{array}_{}–{array}_{}", tasks[i], tasks[end])
            });
            i = end + 1;
        }
    }
    out.extend(plain.into_iter().map(str::to_string));
    out
}

/// A job id's numeric value, for ordering (`u64::MAX`: not a number, after the numbers).
fn numeric(s: &str) -> u64 {
    s.parse().unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(host: &str, job: Option<&str>, endpoint: Option<&str>) -> Writer {
        Writer {
            host: host.into(),
            job: job.map(Into::into),
            endpoint: endpoint.map(Into::into),
        }
    }

    #[test]
    fn a_sharded_run_in_one_line() {
        let mut eps = Vec::new();
        for task in 1..=4u32 {
            let host = if task <= 2 { "node1" } else { "node2" };
            let ep = if task % 2 == 1 {
                "http://gpu1:11434"
            } else {
                "http://gpu2:11434"
            };
            for _ in 0..12 {
                eps.push(vec![w(host, Some(&format!("77_{task}")), Some(ep))]);
            }
        }
        assert_eq!(
            summary(&eps).unwrap(),
            "written on node1 (24 episodes), node2 (24); jobs 77_1–77_4; endpoints http://gpu1:11434, http://gpu2:11434"
        );
    }

    #[test]
    fn many_hosts_are_cut_short_and_resumed_episodes_count_for_each_host() {
        let mut eps: Vec<Vec<Writer>> = (0..9)
            .map(|i| {
                vec![w(
                    &format!("n{i}"),
                    Some(&format!("5_{}", [1, 2, 3, 7, 9, 10, 11, 12, 20][i])),
                    None,
                )]
            })
            .collect();
        // Resumed on n0 after n1 ran it: both hosts made it.
        eps.push(vec![w("n1", Some("6"), None), w("n0", Some("5_1"), None)]);
        eps.push(Vec::new());
        let s = summary(&eps).unwrap();
        assert_eq!(
            s,
            "written on n0 (2 episodes), n1 (2), n2 (1), n3 (1) and 5 more; jobs 5_1–5_3, 5_7, 5_9–5_12, 5_20 and 1 more; 1 episode names no writer (an earlier agrivln or the reference tools wrote it)"
        );
        assert_eq!(summary(&[Vec::new(), Vec::new()]), None);
        assert_eq!(
            summary(&[vec![w("solo", Some("4242"), None)]]).unwrap(),
            "written on solo (1 episode); job 4242"
        );
    }
}
