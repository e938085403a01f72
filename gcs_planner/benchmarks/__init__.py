"""The installed benchmarks behind `gcs-planner bench ...` (Table 2 of the paper, ablation)."""
