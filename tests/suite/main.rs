//! agrivln's integration tests, one binary (one link of the whole dependency tree instead
//! of one per file). Each module is one area; the shared helpers are the `*support` and
//! `common` modules.

mod common;
mod depth_support;
#[allow(dead_code)]
#[path = "../../benches/support/scale.rs"]
mod scale;
mod support;
mod tui_support;

mod annotate_kill;
mod annotate_marks;
mod annotate_tui;
mod check_cli;
mod claim_corpus;
mod claim_rank;
mod claims;
mod claims_sparse;
mod cluster_hosts;
mod cluster_signals;
mod depth_inputs;
mod depth_npz;
mod depth_ort;
mod depth_outputs;
mod depth_tract;
mod early_exit;
mod eval_cli_promises;
mod eval_fixture;
mod eval_interrupt;
mod eval_merge;
mod eval_uncertainty;
mod figure;
mod hostile_cache;
mod hostile_dataset;
mod hostile_depth;
mod hostile_eval;
mod hostile_run;
mod hostile_server;
mod hostile_text;
mod layers;
mod live_consistency;
mod live_tui;
mod marks;
mod misalign;
mod prompts_import;
mod provenance;
mod reference_eval_tool;
mod run_cli;
mod run_cli_promises;
mod runner_http;
mod sample_run;
mod synth;
mod tui_cli;
mod tui_defects;
mod tui_marks;
mod tui_overlay_synth;
mod tui_overlays;
mod tui_scale;
mod tui_snapshots;
mod tui_tmux;
