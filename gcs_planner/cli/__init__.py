"""The `gcs-planner` command line."""
