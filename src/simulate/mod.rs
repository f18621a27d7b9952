//! Past this machine, by simulation (the balancing issue's item 5): frame time,
//! imbalance and compositing traffic for more ranks than one machine holds, from work
//! counters and a network model.
//!
//! The pipeline mirrors the renderer's: a frame's **trace** (`trace`: every tet each
//! ray steps, from the march's CPU twin, independent of any partition) gives any
//! partition's per-part, per-row **counters** (`work`: tet steps and starts, as the GPU
//! counts them); a **deal** (`deal`: the renderer's own dealer and pool, src/balance)
//! turns them into each rank's work, its segments to the pixels' owners and the parts
//! it fetches; the **cost model** (`cost`: cast constants fitted to this device's
//! measured frames, α–β messages, a per-segment composite cost) turns that into time;
//! `sequence` plays a camera sequence through all of it.
//! Work counters and imbalance need no model: they are what the renderer would count.

pub mod cost;
pub mod deal;
pub mod sequence;
pub mod trace;
pub mod work;
