//! ballast: placeholder until the ballast issue lands.
