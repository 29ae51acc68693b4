"""Studies on the verified C: sweeps, hybrid machine vs direct drive, CV speed fluctuation, identified control."""
