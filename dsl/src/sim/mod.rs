//! Plans in physics (`brace simulate`): brace's robot written as MJCF, the terrain read from
//! the model's contacts, and MuJoCo (crate brace-physics) stepping it.
//!
//! | file | holds |
//! | --- | --- |
//! | `settings.rs` | the contact model and step, with documented defaults |
//! | `terrain.rs` | the stationary contacts (point, normal, friction) of a checked model |
//! | `mjcf.rs` | the MJCF writer: bodies, inertias, free base, foot spheres, motors, terrain |
//! | `state.rs` | a MuJoCo robot in brace's q, v and joint order |
//! | `pd.rs` | the tracking controller: joint PD plus feed-forward torque |
//! | `plan.rs` | the plan of a solution: q, v, tau, the recourse gain, the disturbance point |
//! | `run.rs` | the loop: control ticks, physics steps, disturbances, the trace |
//! | `report.rs` | tracking errors, slip, contact loss, deviation, saturation, verdict |
//! | `sweep.rs` | the failure force per push direction, by bisection on the verdict |

mod balance;
mod mjcf;
mod pd;
pub(crate) mod plan;
mod report;
mod run;
mod settings;
mod state;
mod sweep;
mod terrain;

pub use balance::static_balance_torques;
pub use mjcf::{quaternion, write_mjcf};
pub use pd::{ARM_GAINS, LEG_GAINS, PdGains, gains_for};
pub use plan::Plan;
pub use report::{FootReport, JointError, Limits, Report, report};
pub use run::{Push, RunOptions, Trace, simulate};
pub use settings::ContactSettings;
pub use state::RobotSim;
pub use sweep::{DIRECTIONS, DirectionResult, Sweep, sweep};
pub use terrain::{
    StationaryContact, friction_use_max, planned_contact_forces, stationary_contacts,
};
