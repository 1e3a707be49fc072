//! Repeated runs of one condition merged ([`combine_runs`]).

use super::uncertainty::combine;
use super::Metrics;
use crate::data::Estimate;

/// Merges repeated runs of one condition.
///
/// For each metric, over the runs that have it: value = mean of the runs' values; uncertainty = the
/// largest of half the spread across runs (thesis Sec. 5.3.4), the Student-t 95 % expanded standard
/// error of the mean across runs (the module's rule), and the root-mean-square of the runs' own
/// uncertainties — repeating a run does not shrink the error each run carries, part of which is
/// systematic. `samples` = the number of runs with the metric (a single run passes through with
/// `samples = 1`). `cycles` is summed; the steady window is per run and left `None`; the runs'
/// notes are kept, prefixed with the run number, with a note for metrics only some runs have.
pub fn combine_runs(runs: &[Metrics]) -> Metrics {
    let mut out = Metrics::default();
    if runs.is_empty() {
        out.notes.push("no runs to combine".into());
        return out;
    }
    let keys: Vec<&'static str> = runs[0].entries().iter().map(|e| e.0).collect();
    let mut combined: Vec<Option<Estimate>> = Vec::with_capacity(keys.len());
    for (k, key) in keys.iter().enumerate() {
        let vals: Vec<Estimate> = runs.iter().filter_map(|r| r.entries()[k].1).collect();
        if !vals.is_empty() && vals.len() < runs.len() {
            out.notes
                .push(format!("{key}: in {} of {} runs", vals.len(), runs.len()));
        }
        combined.push(combine(&vals));
    }
    for (slot, c) in out.fields_mut().into_iter().zip(combined) {
        *slot = c;
    }
    out.cycles = runs.iter().map(|r| r.cycles).sum();
    for (i, r) in runs.iter().enumerate() {
        for n in &r.notes {
            out.notes.push(format!("run {}: {n}", i + 1));
        }
    }
    out
}
