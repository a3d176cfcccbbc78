//! The simulated robot of the Gymnasium environments: the PID velocity loops ([`pid`]), the
//! wheel-motor plant with seeded slip and noise and exact collisions ([`plant`]), and whole
//! environment steps of many episodes at once, their lidar scans included ([`env`]).
//!
//! The Python classes `trinav.control.pid.VelocityController` and
//! `trinav.sim.plant.DifferentialDrive` implement the same loops and plant; they are what the
//! navigator runs and the reference these are tested against (bit for bit for the loops,
//! within 1e-12 for the plant). The noise differs in its source only: here each episode
//! draws from its own seeded [`rand_pcg::Pcg64Mcg`] (uniform slip and standard normal
//! ground-speed noise through `rand_distr`), four numbers per control step.

pub mod env;
pub mod pid;
pub mod plant;
