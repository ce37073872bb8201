//! The physics settings of a simulation: documented defaults, written into `sim.json`.

use serde::Serialize;

/// MuJoCo's contact model and step. The defaults are what the feet need to hold inside
/// their friction cone: with pyramidal cones or `impratio` 1 soft contacts let stationary
/// feet creep centimetres (docs/simulate.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactSettings {
    /// Physics step (s): 0.5 ms divides the 2.5 ms period of a 400 Hz controller.
    pub timestep: f64,
    /// `elliptic` or `pyramidal` friction cones.
    pub cone: &'static str,
    /// Ratio of frictional to normal constraint impedance (MuJoCo Menagerie's quadrupeds
    /// use 100; MuJoCo's default 1 lets feet creep).
    pub impratio: f64,
    /// `solref` (time constant s, damping ratio): 5 ms, ten physics steps, stiffer than
    /// MuJoCo's 20 ms default, under which the feet sink about a centimetre.
    pub solref: [f64; 2],
    /// `solimp` (MuJoCo's default).
    pub solimp: [f64; 5],
    /// Radius of the sphere at each contact frame (the URDF's foot sphere, 31 mm).
    pub foot_radius: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings {
            timestep: 0.0005,
            cone: "elliptic",
            impratio: 100.0,
            solref: [0.005, 1.0],
            solimp: [0.9, 0.95, 0.001, 0.5, 2.0],
            foot_radius: 0.031,
        }
    }
}
