//! diagnose: placeholder until the diagnosis issue lands.
