//! One module per environment, each implementing [`crate::env::Env`].
