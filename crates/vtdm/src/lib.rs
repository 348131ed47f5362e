//! vtdm: placeholder until its issue lands.
