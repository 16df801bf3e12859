//! The library's integration tests, one module per area (one test binary, so the wgpu stack is
//! linked once). `tests/fuzz.rs` stays a binary of its own: its counting global allocator must
//! not see other tests' allocations.

mod analysis;
mod architecture;
mod backends;
mod dataset;
mod eval;
mod examples;
mod hostile_values;
mod icp;
mod loaders;
mod measures_change;
mod measures_dcre;
mod measures_dcre_map;
mod measures_difficulty;
mod measures_novelty;
mod measures_object_reloc;
mod protocols_render_depth;
mod render_analytic;
mod render_reference;
mod synth;
mod synth_realism;
