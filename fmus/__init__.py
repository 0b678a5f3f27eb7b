"""FMU sources: one folder per FMU (a pythonfmu slave, its readme and reference data) and _shared/, the slave base classes."""
