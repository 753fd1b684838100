//! The integration tests, one crate (one link) with a module per subject;
//! `common` holds the set-ups they share. Run one subject with
//! `cargo test --release --test it dem_friction::`.

mod common;

mod book;
mod calibrate_refine;
mod calibrate_spherolac;
mod calibrate_synthetic;
mod charts_render;
mod cost_model;
mod dem_cohesion;
mod dem_digest;
mod dem_energy;
mod dem_friction;
mod dem_funnel;
mod dem_impact;
mod dem_mesh;
mod dem_threads;
mod design_d_optimal;
mod design_factorial;
mod design_figures;
mod design_lhs;
mod exit_codes;
mod external_liggghts;
mod external_program;
mod external_side_by_side;
mod extremes;
mod figures;
mod fit_extremes;
mod fit_statsmodels;
mod layers;
mod malformed_corpus;
mod model_files;
mod pipeline_resume;
mod scene_physics;
mod scene_run;
mod slurm_array;
mod slurm_point;
mod store_sharing;
mod study_errors;
mod uncertainty_bench;
mod uncertainty_freeflowing;
mod uncertainty_from_fit;
mod uncertainty_propagate;
mod uncertainty_run;
mod uncertainty_salib;
mod uncertainty_sobol;
