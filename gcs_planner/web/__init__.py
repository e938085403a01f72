"""The operator's web page: static files served by `gcs_planner.api.routes.web`."""
