//! The balance controllers of Ch. 2 (§2.4–2.5): observer-based LQR loops for the sagittal flat-foot,
//! sagittal geta-foot and frontal cart-pendulum models, and the desired COP they hand to the
//! full-body mapping.

mod cop;
pub mod full_body;
mod lqr_balance;

pub use cop::{flat_desired_cop, GetaCopModel};
pub use lqr_balance::{
    BalanceConfig, BalancePlane, LqrBalance, DEFAULT_Q_COP, DEFAULT_Q_LEG, DEFAULT_R_O,
};
