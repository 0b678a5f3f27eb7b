"""Co-simulation tooling: SSP system descriptions, the FMU build and the master algorithm."""
