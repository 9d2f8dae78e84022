"""Symbolic derivation of the 12-DOF vehicle model and its export to CasADi (generated/)."""
