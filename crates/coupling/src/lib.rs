//! coupling: placeholder until the coupling issue lands.
