"""The planning core: scenario, terrain, cost, optimisers, smoothing. Pure numpy, no I/O."""
