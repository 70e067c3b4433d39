//! brume-reference: the CPU float64 answers that Brume's accuracy claims are measured
//! against.
//!
//! Data flow: [`closed_form`] holds the analytic oracles of DESIGN.md (homogeneous sun,
//! exponential height fog, point light without extinction), each derived on its own terms
//! and in f64; the reference integrator (per pixel-centre ray, f64, rayon) is tested
//! against them.

pub mod closed_form;
