"""SSP systems: one unpacked SSP 1.0 system per scenario (SystemStructure.ssd, parameter sets, readme)."""
