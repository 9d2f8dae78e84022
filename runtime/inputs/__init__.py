"""What a run is given: maneuvers, scenarios, parameter sets and measured data."""
