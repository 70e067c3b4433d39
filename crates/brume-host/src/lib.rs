//! brume-host: the smallest renderer that gives the fog what an engine would.
//!
//! Data flow: [`Host::new`] uploads the scene's triangles (boxes included) → per frame
//! [`Host::record`] fits four sun cascades to the fog range ([`cascades::fit`]), renders
//! them into one depth atlas, renders the shadowed point and spot lights' faces
//! ([`light_shadows`]) into a second atlas, runs a reversed-Z depth prepass and a surface pass
//! (albedo/π · E_sun · cos · shadow + albedo · L_ambient) into an RGBA32F target, and
//! leaves depth, colour and atlases readable → [`Host::frame_inputs`] describes them (and
//! the host's target for the composite) to `brume_fog::FogPlugin::record`. On the async
//! path [`Host::record_shadows`] and [`Host::record_surfaces`] go into separate command
//! buffers of an [`AsyncFrames`] ring, around the fog's compute phase on its own queue.

#![warn(missing_docs)]

mod async_frames;
pub mod cascades;
mod host;
pub mod light_shadows;

pub use async_frames::{AsyncFrame, AsyncFrames};
pub use host::{Host, HostDesc};
