"""Studies built on the integration core: fits, map fits, sensitivities, sweeps, the paper's experiment."""
