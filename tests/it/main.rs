//! Integration tests, grouped in one binary to keep link time down (every
//! file directly in tests/ would be a binary linked against the whole
//! stack). Modules are named after the capability they prove.

mod bench_peer;
mod common;
mod conditions;
mod contacts;
mod eval_cli;
mod eval_reference;
mod experiment;
mod h36m_data;
mod h36m_malformed;
mod joint_sets;
mod layers;
mod native_training;
mod number_sweep;
mod people_files;
mod plan;
mod plots;
mod predict_batch;
mod predict_fmp;
mod predict_mlp;
mod predict_model_file;
mod predict_onnx;
mod predict_training;
mod protocol_vectors;
mod record;
mod robot;
mod runner;
mod scenario_spec;
mod shield;
mod sim;
mod synthetic_humans;
mod tools;
