"""vehicle-eom: a 12-DOF spatial vehicle model as fast, differentiable simulation code."""
